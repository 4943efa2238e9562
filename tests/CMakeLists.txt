find_package(GTest REQUIRED)
include(GoogleTest)

# Shared test helpers (analytic fixtures live in the library: crest/analytic_surface.h).
file(GLOB CREST_TEST_SUPPORT CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(crest_test_support STATIC ${CREST_TEST_SUPPORT} ${CMAKE_CURRENT_SOURCE_DIR}/support/empty.cpp)
target_link_libraries(crest_test_support PUBLIC crest::crest GTest::gtest)
target_include_directories(crest_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(crest_test_support PUBLIC
  CREST_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  CREST_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  $<$<TARGET_EXISTS:crest_cli>:CREST_CLI_PATH="$<TARGET_FILE:crest_cli>">)
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)

# One executable per test file: test_foo.cpp -> test_foo, every TEST registered with ctest.
file(GLOB CREST_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${CREST_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE crest_test_support GTest::gtest_main)
  target_compile_options(${name} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  if(TARGET crest_cli)
    add_dependencies(${name} crest_cli)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# The README demo's test scores the lines against the sample part's features (app-private scene
# code, see apps/cli_scenes.h).
if(TARGET test_cli_extract)
  target_sources(test_cli_extract PRIVATE ${PROJECT_SOURCE_DIR}/apps/cli_scenes.cpp)
  target_include_directories(test_cli_extract PRIVATE ${PROJECT_SOURCE_DIR}/apps)
endif()

# Consumer test: install crest into a scratch prefix, then configure/build/run a tiny project
# that does find_package(crest) and links crest::crest.
add_test(NAME consumer_install
  COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${CMAKE_CURRENT_BINARY_DIR}/consumer_prefix)
add_test(NAME consumer_configure
  COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR}/consumer -B ${CMAKE_CURRENT_BINARY_DIR}/consumer_build
          -DCMAKE_PREFIX_PATH=${CMAKE_CURRENT_BINARY_DIR}/consumer_prefix -DCMAKE_BUILD_TYPE=Release)
add_test(NAME consumer_build COMMAND ${CMAKE_COMMAND} --build ${CMAKE_CURRENT_BINARY_DIR}/consumer_build)
add_test(NAME consumer_run COMMAND ${CMAKE_CURRENT_BINARY_DIR}/consumer_build/crest_consumer)
set_tests_properties(consumer_install PROPERTIES FIXTURES_SETUP consumer_prefix)
set_tests_properties(consumer_configure PROPERTIES FIXTURES_REQUIRED consumer_prefix FIXTURES_SETUP consumer_cfg)
set_tests_properties(consumer_build PROPERTIES FIXTURES_REQUIRED consumer_cfg FIXTURES_SETUP consumer_bin TIMEOUT 900)
set_tests_properties(consumer_run PROPERTIES FIXTURES_REQUIRED consumer_bin)

# The README's C++ example (apps/examples/*.cpp -> example_<name>): built with the apps and run
# here; each example checks its own result and exits non-zero if it is wrong.
file(GLOB CREST_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/examples/*.cpp)
foreach(src ${CREST_EXAMPLE_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  if(TARGET example_${name})
    add_test(NAME example_${name} COMMAND example_${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
    set_tests_properties(example_${name} PROPERTIES TIMEOUT 120)
  endif()
endforeach()
