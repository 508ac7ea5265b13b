description: rolling hills (about 2 m amplitude, 20 m wavelength) with scattered rocks
terrain:
  generator: rolling
  hill_height_m: 2.0
  hill_wavelength_m: 20.0
goal: {x_m: 22.0, y_m: 0.0, radius_m: 2.0}
