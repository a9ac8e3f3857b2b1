# The behaviour lock (render_lock.txt): every built-in scene, engine and mode, hashed; and crops
# against the whole render.
rtb_add_test(rtb_render_lock_test SOURCES render_lock_test.cpp LIBS rtb_bench_core COST 40)
rtb_add_test(rtb_crop_test SOURCES crop_test.cpp LIBS rtb_bench_core COST 5)
if(TARGET rtb_render_lock_test)
  target_compile_definitions(rtb_render_lock_test PRIVATE RTB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
