# rtbench (the sweep harness), its fuzzers and their tests.
# Engines join when their targets exist in this build; absent ones are reported by rtbench, never
# replaced.

add_library(rtb_bench_core STATIC
  rtbench_sweep.cpp
  rtbench_checksums.cpp
  rtbench_table.cpp
  rtbench_engines.cpp
  rtbench_manifest.cpp
  rtbench_run.cpp
  rtbench_measure.cpp
  rtbench_output.cpp
  rtbench_reference.cpp
  rtbench_pilot.cpp
  rtbench_point.cpp
  rtbench_row.cpp
  rtbench_resume.cpp
  rtbench_scene.cpp
  rtbench_gbench.cpp
  rtbench_shard.cpp
  rtbench_merge.cpp
  rtbench_target.cpp
  rtbench_target_command.cpp)
target_include_directories(rtb_bench_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rtb_bench_core
  PUBLIC rtb_common rtb_naive benchmark::benchmark
  PRIVATE nlohmann_json::nlohmann_json CLI11::CLI11)

if(TARGET rtb_embree)
  target_link_libraries(rtb_bench_core PRIVATE rtb_embree)
  target_compile_definitions(rtb_bench_core PRIVATE RTBENCH_HAVE_EMBREE=1)
endif()
if(TARGET rtb_vulkan)
  target_link_libraries(rtb_bench_core PRIVATE rtb_vulkan)
  target_compile_definitions(rtb_bench_core PRIVATE RTBENCH_HAVE_VULKAN=1)
  if(Vulkan_VERSION)
    target_compile_definitions(rtb_bench_core PRIVATE RTBENCH_VULKAN_VERSION="${Vulkan_VERSION}")
  endif()
endif()
if(RTB_WITH_OIIO)
  # The version header only: OpenImageIO itself is loaded on demand by rtb_common (rtb_oiio).
  target_include_directories(rtb_bench_core PRIVATE $<TARGET_PROPERTY:OpenImageIO::OpenImageIO,INTERFACE_INCLUDE_DIRECTORIES>)
  target_compile_definitions(rtb_bench_core PRIVATE RTBENCH_HAVE_OIIO=1)
endif()

# What the manifest reports about this build.
if(benchmark_VERSION)
  target_compile_definitions(rtb_bench_core PRIVATE RTBENCH_BENCHMARK_VERSION="${benchmark_VERSION}")
endif()
if(RTB_GLSLANG_VALIDATOR)
  execute_process(COMMAND ${RTB_GLSLANG_VALIDATOR} --version OUTPUT_VARIABLE _rtb_glslang ERROR_QUIET)
  string(REGEX MATCH "Glslang Version: [^\n]*" _rtb_glslang "${_rtb_glslang}")
  string(REPLACE "Glslang Version: " "" _rtb_glslang "${_rtb_glslang}")
  if(_rtb_glslang)
    target_compile_definitions(rtb_bench_core PRIVATE RTBENCH_GLSLANG_VERSION="${_rtb_glslang}")
  endif()
endif()
# The code version every row and reference is keyed on (cmake/code_version.cmake: one for the whole tree).
target_compile_definitions(rtb_bench_core PRIVATE RTBENCH_CODE_VERSION="${RTB_CODE_VERSION}"
                                                  RTBENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
string(JOIN "|" _rtb_code_list ${RTB_CODE_VERSION_FILES})

add_executable(rtbench rtbench.cpp)
target_link_libraries(rtbench PRIVATE rtb_bench_core CLI11::CLI11)

rtb_add_test(rtb_bench_test
  SOURCES rtbench_sweep_test.cpp rtbench_table_test.cpp rtbench_test.cpp
          rtbench_shard_test.cpp rtbench_merge_test.cpp rtbench_gbench_test.cpp
          rtbench_output_test.cpp rtbench_reference_test.cpp rtbench_pilot_test.cpp rtbench_point_test.cpp
          rtbench_resume_test.cpp rtbench_row_test.cpp rtbench_scene_test.cpp
  LIBS rtb_bench_core nlohmann_json::nlohmann_json)
if(TARGET rtb_bench_test)
  add_dependencies(rtb_bench_test rtbench)
  target_compile_definitions(rtb_bench_test PRIVATE RTBENCH_EXE="$<TARGET_FILE:rtbench>" RTB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                    RTBENCH_CODE_VERSION_FILES="${_rtb_code_list}")
endif()

# The target search on a synthetic error surface (no rendering).
rtb_add_test(rtb_target_test SOURCES rtbench_target_test.cpp LIBS rtb_bench_core)

if(RTB_FUZZ)
  foreach(t sweep_file plan_file merge_inputs)
    add_executable(${t}_fuzz ${t}_fuzz.cpp)
    target_link_libraries(${t}_fuzz PRIVATE rtb_bench_core)
    target_compile_options(${t}_fuzz PRIVATE -fsanitize=fuzzer)
    target_link_options(${t}_fuzz PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# scripts/plot.py from an interpreter without matplotlib, and the command its README names.
if(RTB_WITH_TESTS)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(Python3_FOUND)
    add_test(NAME Scripts.PlotFindsItsPythonAndNamesTheCommand
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/plot_test.py $<TARGET_FILE:rtbench>
                     ${CMAKE_CURRENT_BINARY_DIR}/plot_test)
    # scripts/engines.json (the scripts' engine list) is what this rtbench's registry lists.
    add_test(NAME Scripts.EngineListMatchesRtbench
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/rtb_engines.py --check $<TARGET_FILE:rtbench>)
    # The crop and estimate benchmarks at a tiny size (their figures come from full-size runs).
    add_test(NAME Scripts.CropCheckTiny
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/crop_check.py --build ${PROJECT_BINARY_DIR}
                     --size 32x24 --depth 3 --repeat 1)
    add_test(NAME Scripts.TargetCheckTiny
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/target_check_test.py ${PROJECT_BINARY_DIR}
                     ${CMAKE_CURRENT_BINARY_DIR}/target_check_test)
    add_test(NAME Scripts.EstimateCheckTiny
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/estimate_check.py --build ${PROJECT_BINARY_DIR}
                     --size 32x24 --depth 4 --runs 1 --tiny)
  endif()
endif()

# submit.sh with a stand-in sbatch that runs the tasks at once: GPU requests, paths, keys.
if(RTB_WITH_TESTS)
  add_test(NAME Slurm.SubmitAsksForGpusAndKeepsPathsAndKeys
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/slurm/submit_test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(Slurm.SubmitAsksForGpusAndKeepsPathsAndKeys PROPERTIES TIMEOUT 300 COST 10)
  # check_devices.py and scaling_table.py on hand-made folders (a second; no Slurm, no GPU).
  if(Python3_FOUND)
    add_test(NAME Slurm.GpuDeviceCheckAndScalingTable
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/slurm/gpu_checks_test.py)
    set_tests_properties(Slurm.GpuDeviceCheckAndScalingTable PROPERTIES TIMEOUT 60)
  endif()
endif()

# The Slurm flow on a real local cluster (scripts/slurm/): skipped (77) without Slurm and munge
# (failed under CI=true: scripts/tool_missing.sh).
# One cluster at a time (RESOURCE_LOCK): each test starts and stops its own.
if(RTB_WITH_TESTS)
  foreach(_case array-merge requeue gres)
    set(_name Slurm.ArrayMergeEqualsSingleProcess)
    if(_case STREQUAL "requeue")
      set(_name Slurm.RequeuedTaskLosesAndDuplicatesNothing)
    elseif(_case STREQUAL "gres")
      set(_name Slurm.GresGpusRunTasksAtOnceAndTheCheckSeesOneDevice)
    endif()
    add_test(NAME ${_name} COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/slurm/cluster_test.sh ${_case} ${PROJECT_BINARY_DIR})
    set_tests_properties(${_name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 RESOURCE_LOCK slurm_cluster COST 30)
  endforeach()
endif()
