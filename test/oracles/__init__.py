"""Independent references of the full model (issue 27): a transcription, an integrator."""
