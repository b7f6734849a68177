# The array geometry whose calibration tools/run-gige-fakes gives lfslamd for the five GigE fake
# cameras (their 240x180 test pattern is not a light field: only the size and count matter).
preset: B
array: {width: 240, height: 180, fx: 297, fy: 297}
room: {texel: 0.012}
