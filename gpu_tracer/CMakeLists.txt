# gpu_tracer/: the Vulkan engine (rtb_vulkan), rt-vulkan and its tests.

# Compiles one GLSL shader to SPIR-V at build time and wraps it as a C header declaring
# `const uint32_t <NAME>[]` (glslangValidator --vn), so the binary needs no shader files at run
# time. Extra arguments are passed to glslangValidator (e.g. -DNAME=1). Appends the header to the
# list variable RTB_SPIRV_HEADERS.
file(GLOB RTB_SHADER_DEPENDS CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*
  ${PROJECT_SOURCE_DIR}/common/shading/*.glsl.h ${PROJECT_SOURCE_DIR}/common/shading/host_device.h)
set(RTB_SPIRV_DIR ${CMAKE_CURRENT_BINARY_DIR}/spirv)
set(RTB_SPIRV_HEADERS "")
function(rtb_compile_shader source name)
  set(out ${RTB_SPIRV_DIR}/${name}.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${RTB_SPIRV_DIR}
    COMMAND ${RTB_GLSLANG_VALIDATOR} --target-env vulkan1.2 -V --quiet ${ARGN} --vn ${name}
            -o ${out} ${CMAKE_CURRENT_SOURCE_DIR}/shaders/${source}
    DEPENDS ${RTB_SHADER_DEPENDS}
    COMMENT "SPIR-V ${name}"
    VERBATIM)
  set(RTB_SPIRV_HEADERS ${RTB_SPIRV_HEADERS} ${out} PARENT_SCOPE)
endfunction()

rtb_compile_shader(trace_query.comp trace_query_comp)
rtb_compile_shader(trace_pipeline.rgen trace_pipeline_rgen)
rtb_compile_shader(trace_pipeline.rgen trace_pipeline_subgroup_rgen -DRTB_SUBGROUP_COUNT=1)
rtb_compile_shader(closest_hit.rchit closest_hit_rchit)
rtb_compile_shader(miss.rmiss miss_rmiss)
rtb_compile_shader(shadow.rmiss shadow_rmiss)
add_custom_target(rtb_vulkan_shaders DEPENDS ${RTB_SPIRV_HEADERS})

add_library(rtb_vulkan vk_loader.cpp vk_instance.cpp vk_device_info.cpp vk_context.cpp vk_descriptors.cpp accel.cpp
                       debug_buffers.cpp vk_shader_binding_table.cpp vk_pipeline.cpp vk_pipeline_cache.cpp vulkan_engine.cpp ${RTB_SPIRV_HEADERS})
add_dependencies(rtb_vulkan rtb_vulkan_shaders)
target_include_directories(rtb_vulkan
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
# Headers only: the loader is opened at run time (vk_loader.cpp), so a machine without libvulkan
# gets a clear error instead of a dynamic-linker failure.
target_link_libraries(rtb_vulkan PUBLIC rtb_common PRIVATE Vulkan::Headers ${CMAKE_DL_LIBS})
# Vulkan structs are zero-initialised the idiomatic way, `T x{sType};`.
target_compile_options(rtb_vulkan PRIVATE -Wno-missing-field-initializers)

add_executable(rt-vulkan rt_vulkan.cpp)
target_link_libraries(rt-vulkan PRIVATE rtb_vulkan CLI11::CLI11)
# The cold-start floor (scripts/gpu_cold_start.py): device, the render's pipeline, one pixel, exit.
add_executable(rt-vulkan-probe rt_vulkan_probe.cpp)
target_link_libraries(rt-vulkan-probe PRIVATE rtb_vulkan)

# The test turns VK_LAYER_KHRONOS_validation on itself (RTB_VALIDATION=0 turns it off) and fails
# on any validation message.
rtb_add_test(rtb_vulkan_test SOURCES vulkan_engine_test.cpp vulkan_trace_pixel_test.cpp LIBS rtb_vulkan rtb_naive rtb_test_support COST 100)  # lavapipe: minutes

# The pipeline cache's header check and file round trip.
rtb_add_test(rtb_pipeline_cache_test SOURCES vk_pipeline_cache_test.cpp LIBS rtb_vulkan)
if(TARGET rtb_pipeline_cache_test)
  target_include_directories(rtb_pipeline_cache_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(rtb_pipeline_cache_test PRIVATE -Wno-missing-field-initializers)
endif()

# The GLSL contract math on the device, against the C++ tables (shading_probe.comp).
rtb_compile_shader(shading_probe.comp shading_probe_comp)
add_custom_target(rtb_probe_shader DEPENDS ${RTB_SPIRV_DIR}/shading_probe_comp.h)
rtb_add_test(rtb_shading_probe_test SOURCES shading_probe_test.cpp LIBS rtb_vulkan)
if(TARGET rtb_shading_probe_test)
  add_dependencies(rtb_shading_probe_test rtb_probe_shader)
  target_include_directories(rtb_shading_probe_test PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
  target_compile_options(rtb_shading_probe_test PRIVATE -Wno-missing-field-initializers)
endif()

# The ceiling benchmark's shaders (bench/micro/vulkan_ceiling.cpp): not part of the engine.
set(_engine_spirv ${RTB_SPIRV_HEADERS})
set(RTB_SPIRV_HEADERS "")
rtb_compile_shader(ceiling.rgen ceiling_rgen)
rtb_compile_shader(ceiling.rchit ceiling_rchit)
rtb_compile_shader(ceiling.rmiss ceiling_rmiss)
rtb_compile_shader(ceiling.comp ceiling_comp)
add_custom_target(rtb_ceiling_shaders DEPENDS ${RTB_SPIRV_HEADERS})
set(RTB_SPIRV_HEADERS ${_engine_spirv})

# rt-vulkan without a loader, a driver or a device, with a driver that cannot start (failing_icd),
# and with the device lost mid-render.
rtb_add_test(rtb_rt_vulkan_test SOURCES rt_vulkan_test.cpp LIBS nlohmann_json::nlohmann_json)
if(TARGET rtb_rt_vulkan_test)
  add_library(rtb_failing_icd MODULE failing_icd.cpp)
  target_link_libraries(rtb_failing_icd PRIVATE Vulkan::Headers)
  target_compile_definitions(rtb_rt_vulkan_test PRIVATE RT_VULKAN_EXE="$<TARGET_FILE:rt-vulkan>"
                                                        RTB_FAILING_ICD="$<TARGET_FILE:rtb_failing_icd>")
  add_dependencies(rtb_rt_vulkan_test rt-vulkan rtb_failing_icd)
endif()

# The debug paths (--trace-pixel, --cost-image) fold away when their specialization constants are off.
find_program(RTB_SPIRV_OPT spirv-opt)
find_program(RTB_SPIRV_DIS spirv-dis)
# Without the SPIR-V tools it is registered still: skipped, or failed under CI=true (tool_missing.sh).
if(RTB_WITH_TESTS AND RTB_SPIRV_OPT AND RTB_SPIRV_DIS)
  add_test(NAME Shaders.DebugPathsFoldAwayWhenOff
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_debug_paths.sh ${RTB_GLSLANG_VALIDATOR} ${RTB_SPIRV_OPT} ${RTB_SPIRV_DIS})
elseif(RTB_WITH_TESTS)
  add_test(NAME Shaders.DebugPathsFoldAwayWhenOff
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/tool_missing.sh "spirv-opt or spirv-dis not found (scripts/setup.sh installs spirv-tools)")
  set_tests_properties(Shaders.DebugPathsFoldAwayWhenOff PROPERTIES SKIP_RETURN_CODE 77)
endif()

# scripts/gpu_cold_start.py against stand-in programs of known start-up cost.
if(RTB_WITH_TESTS)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(Python3_FOUND)
    add_test(NAME Scripts.GpuColdStartStates COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/gpu_cold_start_test.py)
  endif()
endif()
