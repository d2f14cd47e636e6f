"""Grasp stage (seed 3.2, 4.2): contact wrenches, force closure, Ferrari-Canny epsilon,
ranking.  Pure numpy/scipy kernels: arrays in, arrays out, no shapes, no files."""
