"""Design: the truss, its studs and cross-lap joints, and the assembly plan."""

from timbertwin.design.geometry import Box, ConvexHull, ConvexPiece, transform_piece

__all__ = ["Box", "ConvexHull", "ConvexPiece", "transform_piece"]
