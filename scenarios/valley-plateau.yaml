description: rover starts in a valley; the goal lies beyond a plateau on the hill ahead (paper Figs. 3, 15)
terrain:
  generator: valley_plateau
  roughness_m: 0.03
  rocks: {density: 0.05}
  plateau: {height_m: 0.6, edge_x_m: 8.5, length_m: 7.0, flank_slope_deg: 35.0}
# A 4.5 m bootstrap hop lands in the valley and, at its 1.1 m apex, sees over the 0.6 m plateau.
bootstrap_distance_m: 4.5
goal: {x_m: 24.0, y_m: 0.0, radius_m: 2.0}
