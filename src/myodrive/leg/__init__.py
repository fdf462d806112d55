"""The human leg for the exoskeleton experiments: anthropometry and sagittal-plane dynamics."""
