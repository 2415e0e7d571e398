"""mr_inverse_model: Elman and BP inverse models of the MR damper (force -> current)."""
