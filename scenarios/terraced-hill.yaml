description: a hillside of 4.3 m benches and 0.5 m risers steeper than alpha, 2 m up to the goal on the top bench
terrain:
  generator: terraces
  roughness_m: 0.03
  rocks: {density: 0.05}
  terraces: {first_riser_x_m: 5.5, riser_count: 4, riser_height_m: 0.5, riser_slope_deg: 35.0, bench_width_m: 4.3}
max_hops: 8
goal: {x_m: 23.5, y_m: 0.0, radius_m: 2.0}
