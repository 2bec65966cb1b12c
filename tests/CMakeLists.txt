find_package(GTest REQUIRED)
include(GoogleTest)

# Shared test support (asset paths, a validated Vulkan context).
add_library(polytile_test_support STATIC support/test_support.cpp)
target_include_directories(polytile_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(polytile_test_support PUBLIC polytile::polytile GTest::gtest)
target_compile_definitions(polytile_test_support PUBLIC
  POLYTILE_SHARED_ASSETS="${CMAKE_SOURCE_DIR}/../shared/assets"
  POLYTILE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  POLYTILE_CLI="$<TARGET_FILE:polytile_cli>")
polytile_set_warnings(polytile_test_support)

# Tests run on lavapipe with the Khronos validation layer; any validation error fails.
set(POLYTILE_TEST_ENV
  "VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json"
  "POLYTILE_VALIDATION=1"
  "XDG_CACHE_HOME=${CMAKE_BINARY_DIR}/test-cache")

# gtest_discover_tests flattens a list-valued ENVIRONMENT property, so the variables are set
# by a script every test includes instead.
set(env_script "")
foreach(assignment ${POLYTILE_TEST_ENV})
  string(REGEX MATCH "^[^=]+" env_name "${assignment}")
  string(REGEX REPLACE "^[^=]+=" "" env_value "${assignment}")
  string(APPEND env_script "set(ENV{${env_name}} [==[${env_value}]==])\n")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/test_environment.cmake "${env_script}")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/test_environment.cmake)

file(GLOB POLYTILE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(NOT TARGET polytile_viewer)  # configured with -DPOLYTILE_BUILD_VIEWER=OFF
  list(FILTER POLYTILE_TEST_SOURCES EXCLUDE REGEX "/test_viewer\\.cpp$")
endif()
foreach(source ${POLYTILE_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE polytile_test_support GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/host ${STB_INCLUDE_DIR})
  add_dependencies(${name} polytile_cli)
  polytile_set_warnings(${name})
  gtest_discover_tests(${name}
    PROPERTIES TIMEOUT 1200
    DISCOVERY_TIMEOUT 60)
endforeach()

# test_engine_integration installs this build and builds examples/engine_integration against it.
target_compile_definitions(test_engine_integration PRIVATE POLYTILE_BINARY_DIR="${CMAKE_BINARY_DIR}"
  POLYTILE_CMAKE_COMMAND="${CMAKE_COMMAND}" POLYTILE_CMAKE_GENERATOR="${CMAKE_GENERATOR}")
