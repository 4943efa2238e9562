cmake_minimum_required(VERSION 3.16)
# C is required: Debian's PCL config pulls in VTK, whose targets need MPI's C target.
project(crest VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CREST_IS_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(CREST_IS_TOP_LEVEL ON)
endif()
option(CREST_BUILD_TESTS "Build the GoogleTest suite" ${CREST_IS_TOP_LEVEL})
option(CREST_BUILD_APPS "Build the crest command-line tool and benchmarks" ${CREST_IS_TOP_LEVEL})

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PCL 1.10 REQUIRED COMPONENTS common io search kdtree features)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PNG REQUIRED)
# FLANN::FLANN comes from PCL's own FindFLANN (Debian's libflann-dev has no CMake config).
# Spectra is header-only; Debian installs it under /usr/include/Spectra.
find_path(SPECTRA_INCLUDE_DIR Spectra/SymEigsSolver.h REQUIRED)

file(GLOB CREST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
add_library(crest ${CREST_SOURCES})
add_library(crest::crest ALIAS crest)
target_compile_features(crest PUBLIC cxx_std_17)
set_target_properties(crest PROPERTIES CXX_EXTENSIONS OFF EXPORT_NAME crest)
target_include_directories(crest
  PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:include>
    ${PCL_INCLUDE_DIRS}
  PRIVATE
    ${PROJECT_SOURCE_DIR}/src
    ${SPECTRA_INCLUDE_DIR})
# PCL 1.13 was built as C++14: keep Eigen's allocation alignment the same as PCL's,
# or objects allocated on one side and freed on the other crash (PCL 1.14 does this too).
target_compile_definitions(crest PUBLIC EIGEN_HAS_CXX17_OVERALIGN=0 ${PCL_DEFINITIONS})
target_compile_options(crest PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
target_link_libraries(crest
  PUBLIC Eigen3::Eigen ${PCL_LIBRARIES} OpenMP::OpenMP_CXX
  PRIVATE FLANN::FLANN PNG::PNG)

# ---- install + CMake package ------------------------------------------------
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS crest EXPORT crestTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/crest DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT crestTargets NAMESPACE crest:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/crest)
configure_package_config_file(src/cmake/crestConfig.cmake.in
  ${PROJECT_BINARY_DIR}/crestConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/crest)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/crestConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/crestConfig.cmake ${PROJECT_BINARY_DIR}/crestConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/crest)

if(CREST_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(CREST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
