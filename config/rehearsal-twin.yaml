# The twin of scripts/rehearse.sh (its default --twin): colcos-twin's built-in world with a
# 1280 x 720 camera at 10 frames a second. The built-in 1920 x 1080 one cannot be rendered
# at 10 Hz beside the rest on 2 cores (8.5 frames a second at N = 4); this one keeps N = 6
# in real time with every frame tracked (docs/rig.md, "Rehearsal": 0.5 mm, 0.9 degrees p99).
camera:
  image_width_px: 1280
  image_height_px: 720
  focal_px: 1100.0  # the same view as the built-in 1920 x 1080 at 1650: 1.27 mm a pixel at 1.4 m
  rate_hz: 10.0
