"""mr_suspension_control: skyhook and fuzzy-skyhook control, grey wolf tuning, the study, nodes."""
