description: rover starts in a valley; the goal lies beyond a plateau on the hill ahead (paper Figs. 3, 15)
terrain:
  generator: valley_plateau
goal: {x_m: 24.0, y_m: 0.0, radius_m: 2.0}
