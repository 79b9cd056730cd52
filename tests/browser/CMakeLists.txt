# The web viewer in headless Chromium (label browser). Needs node, Debian's
# chromium and playwright-core: npm ci --prefix tests/browser.
# The script resolves playwright-core from its own folder (ESM ignores
# NODE_PATH); NODE_PATH is for anything CommonJS it may load.
add_test(NAME browser_viewer
         COMMAND node ${CMAKE_CURRENT_SOURCE_DIR}/viewer.test.mjs $<TARGET_FILE:vvrd>
                 ${CMAKE_CURRENT_BINARY_DIR}/artifacts $<TARGET_FILE:v4l2fake>)
# Alone: it drives the viewer as an operator would and waits on the daemon's images.
set_tests_properties(browser_viewer PROPERTIES LABELS browser TIMEOUT 300 RUN_SERIAL TRUE
                     ENVIRONMENT NODE_PATH=${CMAKE_CURRENT_SOURCE_DIR}/node_modules)

# The wall: every source as a tile (README "The wall").
add_test(NAME browser_wall
         COMMAND node ${CMAKE_CURRENT_SOURCE_DIR}/wall.test.mjs $<TARGET_FILE:vvrd>
                 ${CMAKE_CURRENT_BINARY_DIR}/artifacts $<TARGET_FILE:v4l2fake>)
set_tests_properties(browser_wall PROPERTIES LABELS browser TIMEOUT 300 RUN_SERIAL TRUE
                     ENVIRONMENT NODE_PATH=${CMAKE_CURRENT_SOURCE_DIR}/node_modules)

# A recorded camera's review: GStreamer's RTSP server recorded, reviewed, back to live.
add_test(NAME browser_review
         COMMAND node ${CMAKE_CURRENT_SOURCE_DIR}/review.test.mjs $<TARGET_FILE:vvrd>
                 ${CMAKE_CURRENT_BINARY_DIR}/artifacts $<TARGET_FILE:v4l2fake>)
set_tests_properties(browser_review PROPERTIES LABELS browser TIMEOUT 300 RUN_SERIAL TRUE
                     ENVIRONMENT NODE_PATH=${CMAKE_CURRENT_SOURCE_DIR}/node_modules)
