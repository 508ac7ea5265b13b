description: Moon, real LROC NAC relief at the Apollo 15 site (2 m DTM); around or over a ridge near Hadley Rille
gravity_mps2: 1.62
terrain:
  generator: dem
  size_m: 64.0
  resolution: 273
  # The 514 m window is mostly level mare (median slope 3.9 deg); its gullied slopes toward Hadley
  # Rille (grid x > 380 m) are the rough part. This 64 m window starts on level ground south of a
  # ridge of 20-30 deg (world y 14..20, x -6..10) with a second one to the north-east; the straight
  # line to the goal crosses it, so the rover must go around its west end or hop over it.
  dem: {path: apollo15, center_x_m: 408.0, center_y_m: 172.0}
  # the 8-bit grid is smoothed by 1 cell (smooth_sigma_cells) so its 0.19 m steps do not become ledges
  roughness_m: 0.03
  roughness_wavelength_m: 4.0
# 25 m and 3.8 m lower, about 6 hops of 2-7 m.
goal: {x_m: -3.0, y_m: 25.0, radius_m: 2.0}
