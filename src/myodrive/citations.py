"""The works myodrive follows, by key: docstrings and figures cite ``[key]`` (or
:func:`cite`) instead of "the paper", so that the two papers (and random seeds) never blur.
``myodrive references`` prints them."""

from __future__ import annotations

from dataclasses import dataclass

from myodrive.errors import ParameterError


@dataclass(frozen=True)
class Reference:
    """One cited work: its short form for figures and the full reference."""

    short: str
    full: str


REFERENCES = {
    "rutter-insect": Reference(
        "Rutter et al.",
        "B. L. Rutter, L. Mu, R. E. Ritzmann, R. D. Quinn: Transforming insect "
        "electromyograms into pneumatic muscle control. Dept. of Mechanical & Aerospace "
        "Engineering, Case Western Reserve University (IEEE).",
    ),
    "fleischer2006": Reference(
        "Fleischer et al. 2006",
        "C. Fleischer, A. Wege, K. Kondak, G. Hommel: Application of EMG signals for "
        "controlling exoskeleton robots. Biomed Tech 51:314-319 (2006), "
        "doi:10.1515/BMT.2006.063.",
    ),
    "winter2009": Reference(
        "Winter 2009",
        "D. A. Winter: Biomechanics and Motor Control of Human Movement, 4th ed. Wiley (2009).",
    ),
    "lloyd2003": Reference(
        "Lloyd & Besier 2003",
        "D. G. Lloyd, T. F. Besier: An EMG-driven musculoskeletal model to estimate muscle "
        "forces and knee joint moments in vivo. J Biomech 36:765-776 (2003).",
    ),
    "flash1985": Reference(
        "Flash & Hogan 1985",
        "T. Flash, N. Hogan: The coordination of arm movements: an experimentally confirmed "
        "mathematical model. J Neurosci 5:1688-1703 (1985).",
    ),
    "riener2002": Reference(
        "Riener et al. 2002",
        "R. Riener, M. Rabuffetti, C. Frigo: Stair ascent and descent at different "
        "inclinations. Gait Posture 15:32-44 (2002).",
    ),
    "pearson1971": Reference(
        "Pearson & Iles 1971",
        "K. G. Pearson, J. F. Iles: Innervation of coxal depressor muscles in the cockroach, "
        "Periplaneta americana. J Exp Biol 54:215-232 (1971).",
    ),
    "festo-dmsp": Reference(
        "Festo DMSP",
        "Festo: Fluidic muscle DMSP/MAS, operating instructions and characteristic curves.",
    ),
    "iso6358": Reference(
        "ISO 6358",
        "ISO 6358-1:2013 Pneumatic fluid power: determination of flow-rate characteristics of "
        "components using compressible fluids.",
    ),
}


def cite(key: str) -> str:
    """The short form of ``key`` (e.g. ``"Fleischer et al. 2006"``) for figures and text."""
    if key not in REFERENCES:
        raise ParameterError(f"no reference {key!r}; known: {sorted(REFERENCES)}")
    return REFERENCES[key].short
