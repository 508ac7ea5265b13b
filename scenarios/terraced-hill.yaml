description: a hillside of 4.3 m benches and 0.5 m risers steeper than alpha, 2 m up to the goal on the top bench
terrain:
  generator: terraces
  roughness_m: 0.03
  rocks: {density: 0.05}
  # Benches 4.3 m level + risers 0.5 m at 35 deg (0.7 m run, ~28 deg after smoothing): a 5 m pitch.
  # Landing: the 0.5-1 m cleared ellipse on both sides plus a 0.1-1 m bounce fits a 4.3 m bench.
  # Sight: a hop from mid-bench k to the far part of bench k+1 is 5-6.5 m with +0.5 m; it peaks
  # d^2/(4(d-h)) = 1.4-1.8 m above its launch, 0.4-0.8 m above bench k+2 (1.0 m up), so that bench's top
  # is in the map when the rover lands on k+1. A riser of 0.5 m is 5x planner.protrusion.threshold_m: a plane fitted
  # on one bench marks the next as an obstacle. Spring: 5-7 m with +0.5 m needs 3.0-3.5 m/s (< 5.47 m/s).
  # Flight clearance: the parabola passes 1 m before its target >= 0.6 m above the bench (clearance 0.1 m).
  terraces: {first_riser_x_m: 5.5, riser_count: 4, riser_height_m: 0.5, riser_slope_deg: 35.0, bench_width_m: 4.3}
# 23.5 m and 2 m up: bootstrap 4 m on the plain (first riser at 5.5 m), then about one bench per hop.
max_hops: 7
goal: {x_m: 23.5, y_m: 0.0, radius_m: 2.0}
