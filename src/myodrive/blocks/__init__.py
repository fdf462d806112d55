"""Blocks and the systems composed of them.

A block is one part of a control system (a wearer, an orthosis's hardware, its sensors, a
myoprocessor, a controller, a safety layer): its own named parameters ``p``, state ``x``,
inputs ``u`` and outputs ``y``, each a numpy record (:mod:`myodrive.blocks.record`), and a
compiled ``tick(t, x, u, p, y)`` run once per declared period. A :class:`System` lists
blocks and the connections of their ports; :func:`compile_system` turns it into one
compiled function that advances every block at its rate, which both the batch runner
(whole run per call, lanes of parameter sets) and the streaming runner (one frame per
call) use, so they give the same numbers. See ``docs/design.md`` for how to add a block.
"""

from myodrive.blocks.block import Block
from myodrive.blocks.record import Spec, record_dtype
from myodrive.blocks.runner import Stream, compile_system, simulate
from myodrive.blocks.system import System

__all__ = ["Block", "Spec", "Stream", "System", "compile_system", "record_dtype", "simulate"]
