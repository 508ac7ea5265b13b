description: the goal on top of a steep-flanked mesa 1 m above a rock-strewn plain (climb to reach it)
terrain:
  generator: mesa
  roughness_m: 0.03
  rocks: {density: 0.08}
  # Height: the rover plans only on what its last flight saw. A 45 deg hop of d peaks d^2/(4(d-h)) above
  # its launch (1.75 m for the 7 m d_max hop on level ground), so a top at 1.0 m is seen from >= 0.75 m
  # above it; much higher and no flight from the plain shows the top (every planner: no_safe_target).
  # 1.0 m is 10x planner.protrusion.threshold_m: from the plain, the RANSAC plane is the plain and the top an obstacle.
  # Spring: landing on top 6-7 m away needs 3.4-3.6 m/s (launch_speed, h = +1 m), under the 5.47 m/s top speed;
  # that parabola is >= 0.7 m above the top 1.5 m before it lands (flight clearance 0.1 m).
  # Flanks 35 deg (> alpha = 20 deg, ~30 deg after the 0.25 m smoothing), 1.4 m wide. Top: radius 5 m,
  # outline wobble <= 0.5 m, so an 8 m disc is level; the 0.5-1 m cleared ellipse plus a 0.1-1 m bounce
  # leaves a 4-5 m wide landing zone. The goal is its centre: the plain is >= 5.5 m away, outside the 2 m
  # goal radius, so the goal is reached only from the top.
  mesa: {height_m: 1.0, center_x_m: 20.0, center_y_m: 0.0, top_radius_m: 5.0, flank_slope_deg: 35.0,
         outline_wobble_m: 0.5}
# 20 m: bootstrap 4 m, 1-2 hops over the plain to the foot (its last flight sees the top), one 4-7 m hop up.
max_hops: 7
goal: {x_m: 20.0, y_m: 0.0, radius_m: 2.0}
