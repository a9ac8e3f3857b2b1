# Fixtures of the engine tests, never linked into a product: the naive reference renders the
# agreement tests compare against (cached), and the checks every engine's tests share (header only).
if(RTB_WITH_TESTS)
  add_library(rtb_test_support STATIC naive_reference.cpp)
  target_link_libraries(rtb_test_support PUBLIC rtb_naive)
  # The cached references are keyed by the tree's one code version (cmake/code_version.cmake), the
  # same that keys rtbench's rows.
  target_compile_definitions(rtb_test_support PRIVATE RTB_REFERENCE_CODE_HASH="${RTB_CODE_VERSION}")
endif()
