"""The studies layer: sweeps, their statistics and figures, the thesis report."""
