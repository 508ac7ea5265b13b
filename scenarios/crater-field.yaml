description: crater field (3-8 m craters with raised rims) on gentle hills, with rocks
terrain:
  generator: crater_field
  hill_height_m: 0.5
  craters: {count: 10}
  rocks: {density: 0.1}
goal: {x_m: 24.0, y_m: 0.0, radius_m: 2.0}
