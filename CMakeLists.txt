cmake_minimum_required(VERSION 3.25)
project(rtbench VERSION 0.1.0 LANGUAGES C CXX)

# Engines and image formats; each ON by default and a clear error when ON but missing.
option(RTB_WITH_EMBREE "Build the Embree CPU engine (rt-embree)" ON)
option(RTB_WITH_VULKAN "Build the Vulkan GPU engine (rt-vulkan)" ON)
option(RTB_WITH_OIIO "Read and write EXR/PNG through OpenImageIO (PFM/PPM always work)" ON)
option(RTB_WITH_BENCH "Build bench/ (rtbench harness and micro-benchmarks; needs Google Benchmark)" ON)
option(RTB_WITH_TESTS "Build the GoogleTest suites" ON)
option(RTB_FUZZ "Build the libFuzzer targets (needs clang; scripts/fuzz.sh)" OFF)
option(RTB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Contract math must round the same everywhere: no fast-math, no fused multiply-add contraction.
add_compile_options(-Wall -Wextra -ffp-contract=off)
if(RTB_SANITIZE OR RTB_FUZZ)
  # Sanitized code everywhere (the fuzzers also need it in the libraries they call).
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RTB_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage feedback from the libraries too
endif()

# Finds a required package for an option, failing with one clear line naming option and package.
macro(rtb_require option pkg debian)
  find_package(${pkg} ${ARGN} QUIET)
  if(NOT ${pkg}_FOUND)
    message(FATAL_ERROR "${option}=ON needs ${pkg} (Debian package ${debian}); install it "
                        "(scripts/setup.sh does) or configure with -D${option}=OFF")
  endif()
endmacro()

find_package(glm REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

if(RTB_WITH_OIIO)
  rtb_require(RTB_WITH_OIIO OpenImageIO libopenimageio-dev)
  # Debian 12's OpenImageIO config lists OpenCV's include folder even when OpenCV is not installed;
  # drop include folders that do not exist rather than pull in OpenCV.
  get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
  set(_oiio_keep "")
  foreach(_d IN LISTS _oiio_inc)
    if(EXISTS "${_d}")
      list(APPEND _oiio_keep "${_d}")
    endif()
  endforeach()
  set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_keep}")
endif()
if(RTB_WITH_EMBREE)
  rtb_require(RTB_WITH_EMBREE embree libembree-dev 3)
  rtb_require(RTB_WITH_EMBREE TBB libtbb-dev)
endif()
if(RTB_WITH_VULKAN)
  rtb_require(RTB_WITH_VULKAN Vulkan libvulkan-dev)
  find_program(RTB_GLSLANG_VALIDATOR glslangValidator)
  if(NOT RTB_GLSLANG_VALIDATOR)
    message(FATAL_ERROR "RTB_WITH_VULKAN=ON needs glslangValidator (Debian package glslang-tools); "
                        "install it (scripts/setup.sh does) or configure with -DRTB_WITH_VULKAN=OFF")
  endif()
endif()
if(RTB_WITH_BENCH)
  rtb_require(RTB_WITH_BENCH benchmark libbenchmark-dev)
endif()
if(RTB_WITH_TESTS)
  enable_testing()
  rtb_require(RTB_WITH_TESTS GTest libgtest-dev)
  include(GoogleTest)
endif()

# One GoogleTest binary per library, registered with CTest.
function(rtb_add_test name)
  if(NOT RTB_WITH_TESTS)
    return()
  endif()
  # COST: ctest starts costlier tests first (-j2: the longest ones should not start last).
  cmake_parse_arguments(T "" "COST" "SOURCES;LIBS" ${ARGN})
  if(NOT T_COST)
    set(T_COST 0)
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "RTB_TEST_CACHE=${PROJECT_BINARY_DIR}/test-cache" COST ${T_COST})
endfunction()

# MD5 over the contents of the given files, in order: the code version that keys caches of rendered
# images (the tests' naive references, rtbench's rows and references). CMake runs again when any of
# the files changes, so the hash compiled into a binary is that of the sources it was built from.
function(rtb_source_hash var)
  set(_all "")
  foreach(f IN LISTS ARGN)
    file(MD5 ${f} _h)
    string(APPEND _all ${_h})
  endforeach()
  string(MD5 _all "${_all}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${ARGN})
  set(${var} ${_all} PARENT_SCOPE)
endfunction()

include(cmake/code_version.cmake)

add_subdirectory(common)
add_subdirectory(cpu_tracer)
if(RTB_WITH_VULKAN)
  add_subdirectory(gpu_tracer)
endif()
if(RTB_WITH_BENCH)
  add_subdirectory(bench)
endif()

# The scripts that turn results into tables (standard-library Python, so any python3 will do).
if(RTB_WITH_TESTS)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(Python3_FOUND)
    add_test(NAME Scripts.CrossMachineTable COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/cross_machine_test.py)
    add_test(NAME Results.ReadmeMatchesTheCommittedResults
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/cross_machine.py --check)
    add_test(NAME Scripts.EngineListNamesAndOrder COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/rtb_engines_test.py)
    add_test(NAME Scripts.LongFunctionsTable COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/long_functions_test.py)
    add_test(NAME Scripts.PredictorAndItsBackTest COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/rtbench_predict_test.py)
    add_test(NAME Scripts.ColdStartCacheAndRunNumbers COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/cold_start_test.py)
    add_test(NAME Scripts.FolderReadmeMethodsAndBackTest COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/plot_readme_test.py)
    # Every committed folder's README is what plot.py writes from the folder's raw files.
    file(GLOB _rtb_result_csvs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/results/*/rtbench.csv)
    foreach(_csv IN LISTS _rtb_result_csvs)
      get_filename_component(_dir ${_csv} DIRECTORY)
      get_filename_component(_machine ${_dir} NAME)
      add_test(NAME Results.FolderReadmeMatches.${_machine}
               COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/plot.py ${_dir} --check)
    endforeach()
    file(GLOB _rtb_ceilings CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/results/*/ceiling/one_thread.txt)
    foreach(_txt IN LISTS _rtb_ceilings)
      get_filename_component(_dir ${_txt} DIRECTORY)
      get_filename_component(_machine ${_dir} DIRECTORY)
      get_filename_component(_machine ${_machine} NAME)
      add_test(NAME Results.CeilingReadmeMatches.${_machine}
               COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/ceiling_readme.py ${_dir} --check)
    endforeach()
    add_test(NAME Scripts.ColdStartBreaksDownARender
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/cold_start.py test
                     ${PROJECT_BINARY_DIR}/cold_start_test.csv --bin-dir ${PROJECT_BINARY_DIR} --engines naive
                     --naive-size 8x6 --configs 0:1,2:2 --runs 1)
    add_test(NAME Scripts.ReportGenerator COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/report_test.py)
    # With the harness built, a bundle's round trip also goes through rtbench merge.
    set(_rtb_merge "")
    if(TARGET rtbench)
      set(_rtb_merge --rtbench $<TARGET_FILE:rtbench>)
    endif()
    add_test(NAME Scripts.ResultBundles COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/bundle_test.py ${_rtb_merge})
    add_test(NAME Results.ReportsMatchTheCommittedResults
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/report.py --all --check)
  endif()
  # The HTML reports in a real browser: Playwright in the venv scripts/setup.sh makes, Debian's headless Chromium.
  set(RTB_BROWSER_PYTHON /opt/rtbench-venv/bin/python CACHE FILEPATH "Python with Playwright (scripts/setup.sh)")
  add_test(NAME Scripts.ReportInABrowser COMMAND ${RTB_BROWSER_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/report_test.py --browser)
  set_tests_properties(Scripts.ReportInABrowser PROPERTIES TIMEOUT 180)
endif()

# C++ sources follow .clang-format (scripts/format.sh applies it); skipped (77) without clang-format,
# failed under CI=true (scripts/tool_missing.sh).
if(RTB_WITH_TESTS)
  add_test(NAME Style.ClangFormat COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/format.sh --check)
  set_tests_properties(Style.ClangFormat PROPERTIES SKIP_RETURN_CODE 77)
  add_test(NAME Scripts.MissingToolFailsUnderCI COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/tool_missing_test.sh)
endif()
