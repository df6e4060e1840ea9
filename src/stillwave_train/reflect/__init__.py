"""Reflection network: the synthetic dataset and the training script."""
