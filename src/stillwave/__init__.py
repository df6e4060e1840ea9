"""stillwave: realistic, endlessly looping water animation from a single still photograph.

An implementation of Sugimoto, He, Liao and Sander, "Water Simulation and Rendering from a
Still Photograph", SIGGRAPH Asia 2022.
"""

__version__ = "0.1.0"
