"""The rig's physical world, emulated for a rehearsal (``colcos-twin``): the screen's light,
the robots' bodies, the radio and the camera, talking to the real drivers only through the
interfaces the hardware uses (the display's frame, a pseudo-terminal per dongle, camera
images)."""
