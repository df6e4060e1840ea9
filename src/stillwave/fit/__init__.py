"""Estimating the render parameters from the photo (paper §4): energy, searches, colour solve."""
