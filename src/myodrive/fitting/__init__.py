"""Fitting an objective's parameters (the insect's transform, the knee orthosis's control
gains, any :class:`~myodrive.fitting.objective.Objective`): one ask/tell optimiser interface
([rutter-insect]'s extended SMD, CMA-ES, Nelder-Mead, Powell, random search), [rutter-insect]'s run
protocol with a durable, resumable evaluation log, a plant server and client, and the
run's report."""
