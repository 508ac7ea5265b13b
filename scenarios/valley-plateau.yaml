description: rover starts in a valley; the goal lies beyond a plateau on the hill ahead (paper Figs. 3, 15)
terrain:
  generator: valley_plateau
  roughness_m: 0.03
  rocks: {density: 0.05}
  plateau: {height_m: 2.0, edge_x_m: 5.0, length_m: 7.0, flank_slope_deg: 38.0}
goal: {x_m: 24.0, y_m: 0.0, radius_m: 2.0}
