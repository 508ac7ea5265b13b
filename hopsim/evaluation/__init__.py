"""Evaluation against the ground truth: the only code (with the mission's bookkeeping) that may read it.

The rover's stages (perception, planning, sim, robot, render) never import
``hopsim.terrain.groundtruth``; tests/test_no_ground_truth.py checks it.
"""
