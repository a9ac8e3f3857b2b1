# The one code version of this tree: an MD5 over every source that can change an image, a ray count
# or a timing (scene model and loaders, shading, integrator, engines, shaders, the error metrics, and
# the harness that times, pilots and records them), tests, their helpers and the command-line front
# ends left out. rtbench keys its rows and references on it (RTBENCH_CODE_VERSION) and the tests key
# their cached naive references on it (RTB_REFERENCE_CODE_HASH), so both change together.
# Included once from the top-level CMakeLists.txt, after rtb_source_hash.
file(GLOB_RECURSE RTB_CODE_VERSION_FILES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/common/include/*.h ${PROJECT_SOURCE_DIR}/common/shading/*
  ${PROJECT_SOURCE_DIR}/common/src/*.cpp ${PROJECT_SOURCE_DIR}/common/src/*.h
  ${PROJECT_SOURCE_DIR}/cpu_tracer/*.h ${PROJECT_SOURCE_DIR}/cpu_tracer/*.cpp
  ${PROJECT_SOURCE_DIR}/gpu_tracer/*.h ${PROJECT_SOURCE_DIR}/gpu_tracer/*.cpp ${PROJECT_SOURCE_DIR}/gpu_tracer/shaders/*
  ${PROJECT_SOURCE_DIR}/bench/harness/rtbench*.cpp ${PROJECT_SOURCE_DIR}/bench/harness/rtbench*.h)
list(FILTER RTB_CODE_VERSION_FILES EXCLUDE REGEX "(_test\\.cpp|_test_[a-z]+\\.h|/rt_[a-z]+\\.cpp|/cli\\.cpp)$")
list(SORT RTB_CODE_VERSION_FILES)
rtb_source_hash(_rtb_code_md5 ${RTB_CODE_VERSION_FILES})
string(SUBSTRING ${_rtb_code_md5} 0 16 RTB_CODE_VERSION)
