description: flat, rock-strewn plain; the protrusion planner's home ground (paper Sec. III, Fig. 5)
terrain:
  generator: flat_rocky
  roughness_m: 0.03
  rocks: {density: 0.3, mean_radius_m: 0.12, max_radius_m: 0.6}
goal: {x_m: 20.0, y_m: 0.0, radius_m: 2.0}
