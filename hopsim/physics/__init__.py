"""Physics shared by the simulator and the planner: ballistic flight, launch geometry, the bounce model.

Pure functions of numbers (no MuJoCo, no terrain): the simulator aims with them and the planner predicts
with them, so one definition serves both sides of the layer order (docs/architecture.md).
"""
