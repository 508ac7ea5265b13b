description: Mars, real HiRISE relief (1 m DTM); from a gentle bench up a steep 20-40 deg rise to the bench above
gravity_mps2: 3.71
terrain:
  generator: dem
  size_m: 48.0
  # The grid is 69.7 x 120.2 m and mostly steeper than alpha = 20 deg (median 21 deg); its north third
  # (grid y > 72 m) is the only gentle part. This 48 m window (grid x 21..69, y 72..120) puts the start
  # on a gentle bench near the north edge; a 4-5 m wide rise of 20-40 deg (world y -5..-10) climbs
  # 2 m to a second bench where the goal lies, so the straight line crosses unsafe ground (about a
  # quarter of it) and the rover must hop over the rise or find its gentler western end.
  dem: {path: mars-hirise, center_x_m: 45.0, center_y_m: 96.0}
  # sub-metre detail the 1 m grid cannot resolve; more than ~0.03 m at 2 m makes the bench itself too rough
  roughness_m: 0.02
  roughness_wavelength_m: 2.0
  rocks: {density: 0.05}
# 18 m and 3.5 m higher, 3-4 planned hops. At 3.71 m/s^2 the spring's top speed (5.47 m/s, launch
# calibration) carries 8.1 m on level ground: a 7 m hop (d_max) needs 5.10 m/s, so only hops shorter
# than ~5 m can climb more than 1 m; uphill is what makes this harder than the Moon.
goal: {x_m: 6.0, y_m: -17.0, radius_m: 2.0}
