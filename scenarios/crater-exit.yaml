description: start on the floor of a 30 m crater, up two 0.65 m benches and over the raised rim to the goal outside
terrain:
  generator: terraced_crater
  roughness_m: 0.03
  rocks: {density: 0.06}
  terraced_crater: {floor_radius_m: 5.0, rim_radius_m: 15.0, depth_m: 1.0, rim_height_m: 0.3, bench_count: 1,
                    gentle_slope_deg: 14.0, steep_slope_deg: 30.0, gentle_azimuth_deg: 120.0,
                    gentle_half_width_deg: 35.0}
max_hops: 7
goal: {x_m: 22.0, y_m: 0.0, radius_m: 2.0}
