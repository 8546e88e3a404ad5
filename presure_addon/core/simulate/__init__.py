"""Scan simulator: rooms with ground truth, ray-cast the way the thesis rig sees them."""
