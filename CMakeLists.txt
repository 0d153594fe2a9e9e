cmake_minimum_required(VERSION 3.18)
project(graspvision VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(GV_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GV_BUILD_TESTS "Build the unit tests" ON)
option(GV_BUILD_BENCH "Build the Google Benchmark micro-benchmarks" ON)

add_compile_options(-Wall -Wextra)
# Several build folders (Release, ASan) compile the same sources; ccache makes that cheap.
find_program(GV_CCACHE ccache)
if(GV_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${GV_CCACHE})
endif()
if(GV_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d flann calib3d aruco)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(orocos_kdl REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
if(GV_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()

# Where the embedded default data lives; the CLI falls back to it when GRASPVISION_DATA is unset.
set(GV_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")
# Where OpenCV's sample images are (Debian package opencv-doc); tests use them as real data.
set(GV_OPENCV_SAMPLES "/usr/share/doc/opencv-doc/examples/data")

# gv_add_layer(NAME DEPS <targets...>)
# One static library per folder under src/graspvision/<NAME>/ (sources: *.cc except *_test.cc),
# linked PUBLIC to the layers and packages it depends on, so the build enforces the layering.
# Tests beside the code (*_test.cc) become one executable <NAME>_test registered with CTest.
function(gv_add_layer NAME)
  cmake_parse_arguments(L "" "" "DEPS" ${ARGN})
  set(dir "${CMAKE_CURRENT_SOURCE_DIR}/src/graspvision/${NAME}")
  file(GLOB srcs CONFIGURE_DEPENDS "${dir}/*.cc")
  file(GLOB tests CONFIGURE_DEPENDS "${dir}/*_test.cc")
  if(tests)
    list(REMOVE_ITEM srcs ${tests})
  endif()
  if(srcs)
    set(scope PUBLIC)
    add_library(gv_${NAME} STATIC ${srcs})
  else()  # a planned layer with no code yet
    set(scope INTERFACE)
    add_library(gv_${NAME} INTERFACE)
  endif()
  target_include_directories(gv_${NAME} ${scope} "${CMAKE_CURRENT_SOURCE_DIR}/src")
  target_link_libraries(gv_${NAME} ${scope} ${L_DEPS})
  target_compile_definitions(gv_${NAME} ${scope}
    GV_DATA_DIR="${GV_DATA_DIR}" GV_VERSION="${PROJECT_VERSION}")
  if(GV_BUILD_TESTS AND tests)
    add_executable(${NAME}_test ${tests})
    target_link_libraries(${NAME}_test PRIVATE gv_${NAME} GTest::gtest GTest::gtest_main GTest::gmock)
    target_compile_definitions(${NAME}_test PRIVATE
      GV_OPENCV_SAMPLES="${GV_OPENCV_SAMPLES}" GV_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/test_tmp")
    gtest_discover_tests(${NAME}_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${NAME})
  endif()
endfunction()

# Layers, lowest first. A layer may depend only on layers above it in this list.
gv_add_layer(core DEPS ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
gv_add_layer(geometry DEPS gv_core)
gv_add_layer(sim DEPS gv_geometry PkgConfig::APRILTAG)
gv_add_layer(features DEPS gv_core)
gv_add_layer(recognition DEPS gv_features gv_geometry)
gv_add_layer(calib DEPS gv_geometry)
gv_add_layer(localization DEPS gv_recognition gv_calib)
gv_add_layer(fiducial DEPS gv_geometry PkgConfig::APRILTAG)
# fiducial preprocessing denoises with cv::fastNlMeansDenoising (opencv_photo).
target_link_libraries(gv_fiducial PUBLIC opencv_photo)
add_library(gv_orocos_kdl INTERFACE)
target_link_libraries(gv_orocos_kdl INTERFACE ${orocos_kdl_LIBRARIES})
target_include_directories(gv_orocos_kdl INTERFACE ${orocos_kdl_INCLUDE_DIRS})
# URDF arms: urdfdom parses, kdl_parser builds the KDL tree. Debian's kdl_parser CMake config needs
# ament (ROS 2 build tooling), so the library and header are found directly.
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
find_library(GV_KDL_PARSER_LIBRARY kdl_parser REQUIRED)
find_path(GV_KDL_PARSER_INCLUDE_DIR kdl_parser/kdl_parser.hpp REQUIRED)
add_library(gv_kdl_parser INTERFACE)
target_link_libraries(gv_kdl_parser INTERFACE ${GV_KDL_PARSER_LIBRARY} PkgConfig::URDFDOM gv_orocos_kdl)
target_include_directories(gv_kdl_parser INTERFACE ${GV_KDL_PARSER_INCLUDE_DIR})
gv_add_layer(kinematics DEPS gv_core gv_orocos_kdl gv_kdl_parser)
gv_add_layer(pipeline DEPS gv_localization gv_fiducial gv_kinematics gv_calib)
gv_add_layer(experiments DEPS gv_pipeline gv_sim)
# Localization tests render stereo scenes (sim is above localization, so only the test links it).
if(TARGET localization_test)
  target_link_libraries(localization_test PRIVATE gv_sim)
endif()
# Recognition tests render tools with exact ground truth (sim/tools.h); only the test links sim.
if(TARGET recognition_test)
  target_link_libraries(recognition_test PRIVATE gv_sim)
endif()
# Fiducial tests render tags through the simulator's camera encoding (gamma 2.2); only the test links sim.
if(TARGET fiducial_test)
  target_link_libraries(fiducial_test PRIVATE gv_sim)
endif()

# The command-line tool: every cli/*.cc registers its subcommand itself (see cli/command.h), so
# the sources are compiled straight into the executable (no static library to drop them).
file(GLOB GV_CLI_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/graspvision/cli/*.cc")
file(GLOB GV_CLI_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/graspvision/cli/*_test.cc")
if(GV_CLI_TESTS)
  list(REMOVE_ITEM GV_CLI_SOURCES ${GV_CLI_TESTS})
endif()
add_executable(graspvision ${GV_CLI_SOURCES})
target_link_libraries(graspvision PRIVATE gv_experiments CLI11::CLI11)

if(GV_BUILD_TESTS)
  # End-to-end CLI tests: run the built executable, check exit codes and JSON (tests/cli/*.sh).
  file(GLOB GV_CLI_SCRIPTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/cli/*.sh")
  foreach(script ${GV_CLI_SCRIPTS})
    get_filename_component(tname ${script} NAME_WE)
    add_test(NAME cli.${tname} COMMAND bash ${script} $<TARGET_FILE:graspvision>
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(cli.${tname} PROPERTIES LABELS cli
      ENVIRONMENT "GRASPVISION_DATA=${GV_DATA_DIR};GV_OPENCV_SAMPLES=${GV_OPENCV_SAMPLES}")
  endforeach()
endif()

if(GV_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    file(GLOB GV_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench/*_bench.cc")
    foreach(src ${GV_BENCH_SOURCES})
      get_filename_component(bname ${src} NAME_WE)
      add_executable(${bname} ${src})
      target_link_libraries(${bname} PRIVATE gv_experiments benchmark::benchmark)
      target_compile_definitions(${bname} PRIVATE GV_OPENCV_SAMPLES="${GV_OPENCV_SAMPLES}")
    endforeach()
  endif()
endif()
