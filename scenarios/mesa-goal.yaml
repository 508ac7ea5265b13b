description: the goal on top of a steep-flanked mesa 1 m above a rock-strewn plain (climb to reach it)
terrain:
  generator: mesa
  roughness_m: 0.03
  rocks: {density: 0.08}
  mesa: {height_m: 1.0, center_x_m: 20.0, center_y_m: 0.0, top_radius_m: 5.0, flank_slope_deg: 35.0,
         outline_wobble_m: 0.5}
max_hops: 8
goal: {x_m: 20.0, y_m: 0.0, radius_m: 2.0}
