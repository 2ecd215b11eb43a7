"""Muscle curves: quintic Bézier corner curves and their constructors."""
from vexatlab.curves.bezier import BezierCurve, corner_control_points, curviness_to_c

__all__ = ["BezierCurve", "corner_control_points", "curviness_to_c"]
