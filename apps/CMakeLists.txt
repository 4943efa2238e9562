# The crest command: one executable, one source file per subcommand (apps/cli_*.cpp).
file(GLOB CREST_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli_*.cpp)
if(CREST_CLI_SOURCES)
  add_executable(crest_cli ${CREST_CLI_SOURCES})
  set_target_properties(crest_cli PROPERTIES OUTPUT_NAME crest)
  target_link_libraries(crest_cli PRIVATE crest::crest)
  target_compile_options(crest_cli PRIVATE -Wall -Wextra -Wno-unused-parameter)
  install(TARGETS crest_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# Benchmarks: bench_*.cpp, each its own executable (never run by ctest).
file(GLOB CREST_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${CREST_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE crest::crest)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
endforeach()

# Examples of using the classes in a PCL pipeline: built here, run by the tests.
file(GLOB CREST_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/examples/*.cpp)
foreach(src ${CREST_EXAMPLE_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(example_${name} ${src})
  target_link_libraries(example_${name} PRIVATE crest::crest)
endforeach()
