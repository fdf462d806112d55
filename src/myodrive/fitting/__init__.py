"""Finding the transform's parameters: one ask/tell optimiser interface (the paper's extended
SMD, CMA-ES, Nelder-Mead, Powell, random search), the paper's run protocol with a durable,
resumable evaluation log."""
