description: start on the floor of a 30 m crater, up two 0.65 m benches and over the raised rim to the goal outside
terrain:
  generator: terraced_crater
  roughness_m: 0.03
  rocks: {density: 0.06}
  # Depth: the climb floor -> rim crest (1.0 m deep + 0.3 m rim) is two risers of 0.65 m, centred at
  # r = 7.5 and 12.5 m: 30 deg (1.1 m run, ~28 deg after smoothing) everywhere but one slumped sector. Each
  # step must be seen from the flight that lands below it: floor (x ~ 4 m) -> bench is 5.5-6 m with +0.65 m
  # and peaks d^2/(4(d-h)) = 1.6-1.7 m above the floor, ~0.35 m above the crest; bench -> crest/apron
  # (5-7 m, +0.65 m) peaks 0.9-1.2 m above the crest, so the plain beyond the rim is in that map. Two steps
  # of <= 0.65 m with >= 3.5 m benches is what the 10 m from floor edge to crest holds: 1.3 m in all.
  # Landing areas: floor radius 5 m (level out to ~6.5 m: the 4 m bootstrap hop and its bounce land on
  # it), one 3.9 m bench, the crest plus the apron ((R/r)^3 decay, <= 3.5 deg) outside. Protrusion: 0.65 m
  # steps are 6.5x planner.protrusion.threshold_m and the staircase departs +-0.25 m from any plane, so its RANSAC
  # plane holds one level. The gentle sector (120 +- 35 deg): risers 14 deg, a wall under alpha all the
  # way up, placed off the goal line: with it facing the goal (tuning, seed 0) protrusion's plane tilted
  # 10-12 deg onto the wall and climbed out too. Spring: <= 3.6 m/s (< 5.47 m/s top speed).
  terraced_crater: {floor_radius_m: 5.0, rim_radius_m: 15.0, depth_m: 1.0, rim_height_m: 0.3, bench_count: 1,
                    gentle_slope_deg: 14.0, steep_slope_deg: 30.0, gentle_azimuth_deg: 120.0,
                    gentle_half_width_deg: 35.0}
# 22 m: bootstrap on the floor, floor -> bench -> crest or apron -> plain, about 5 hops.
max_hops: 7
goal: {x_m: 22.0, y_m: 0.0, radius_m: 2.0}
