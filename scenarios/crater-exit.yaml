description: start on the floor of a 28 m crater with a benched wall and a raised rim; the goal lies outside
terrain:
  generator: terraced_crater
  roughness_m: 0.03
  rocks: {density: 0.06}
  terraced_crater: {floor_radius_m: 5.5, rim_radius_m: 14.0, depth_m: 1.5, rim_height_m: 0.3, bench_count: 1,
                    gentle_slope_deg: 17.0, steep_slope_deg: 30.0, gentle_azimuth_deg: 0.0,
                    gentle_half_width_deg: 70.0}
max_hops: 8
goal: {x_m: 21.0, y_m: 0.0, radius_m: 2.0}
