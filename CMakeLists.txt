cmake_minimum_required(VERSION 3.25)
project(heed VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(HEED_BUILD_TESTS "Build the unit tests" ON)
option(HEED_BUILD_BENCH "Build the benchmarks" ON)
option(HEED_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

add_compile_options(-Wall -Wextra)
# GCC 12 reports a false -Wrestrict inside std::string concatenation at -O3 (GCC bug 105329).
add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
if(HEED_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
# libFuzzer targets (fuzz/, preset `fuzz`, clang): the library instrumented for coverage with
# ASan + UBSan; only the fuzz targets and their smoke test are meant to be built there.
option(HEED_FUZZ "Build the libFuzzer targets under fuzz/ (clang)" OFF)
if(HEED_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=all -g)
  add_link_options(-fsanitize=address,undefined)
endif()
# ThreadSanitizer (preset `tsan`): the library, CLI and the parallel-path tests.
option(HEED_TSAN "Build with ThreadSanitizer" OFF)
if(HEED_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=thread)
endif()

find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# heed's core (status, drive types, geometry, CSV, config files, time): what every module,
# the recording codec too, stands on.
add_library(heed_core
  src/core/camera.cc
  src/core/config_file.cc
  src/core/csv.cc
  src/core/csv_parts.cc
  src/core/memory.cc
  src/core/progress.cc
  src/core/drive.cc
  src/core/geometry.cc
  src/core/time.cc
)
target_include_directories(heed_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(heed_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(heed_core PRIVATE $<$<CXX_COMPILER_ID:GNU>:-fno-semantic-interposition>)
target_link_libraries(heed_core PUBLIC fmt::fmt Threads::Threads Eigen3::Eigen)

# The core library: no ROS, no CLI.
add_library(heed_lib
  src/attention/analysis.cc
  src/attention/cascade.cc
  src/attention/cases.cc
  src/attention/conditioning.cc
  src/attention/evidence.cc
  src/attention/fixations.cc
  src/attention/gaze.cc
  src/attention/kmeans.cc
  src/attention/metrics.cc
  src/io/drive_folder.cc
  src/io/drive_folder_writer.cc
  src/io/sites.cc
  src/io/kitti.cc
  src/io/boxes.cc
  src/perception/kitti_lidar.cc
  src/perception/lidar_camera.cc
  src/io/model_json.cc
  src/io/output_dir.cc
  src/report/html_report.cc
  src/report/svg.cc
  src/report/tables.cc
  src/sim/study.cc
  src/sim/worlds.cc
  src/tracking/config.cc
  src/tracking/gmphd.cc
  src/tracking/kitti.cc
  src/tracking/metrics.cc
  src/tracking/vo_ma.cc
  src/tracking/track_detections.cc
)
target_include_directories(heed_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# PIC because the vision plugin links it too; without semantic interposition the compiler may
# still inline and call its functions directly (as in a non-PIC build).
set_target_properties(heed_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(heed_lib PRIVATE $<$<CXX_COMPILER_ID:GNU>:-fno-semantic-interposition>)
target_link_libraries(heed_lib PUBLIC heed_core fmt::fmt yaml-cpp nlohmann_json::nlohmann_json Threads::Threads
  Eigen3::Eigen)

# Recordings (docs/method.md M10): ROS 1 bags and MCAP read without a ROS runtime; the containers
# and the message codec only, on heed's core alone (a library one could lift out).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(BZip2 REQUIRED)
find_package(ZLIB REQUIRED)  # CRC-32 of MCAP chunks and sections
add_library(heed_recording
  src/recording/bag.cc
  src/recording/bag_writer.cc
  src/recording/recording.cc
  src/recording/schema.cc
  src/recording/decode.cc
  src/recording/json.cc
  src/recording/field_reader.cc
  src/recording/mcap.cc
  src/recording/mcap_chunk_stream.cc
  src/recording/mcap_writer.cc
  src/recording/open.cc
  src/recording/json_message.cc
  src/recording/protobuf_message.cc
)
target_link_libraries(heed_recording PUBLIC heed_core PRIVATE PkgConfig::LZ4 PkgConfig::ZSTD
  BZip2::BZip2 yaml-cpp nlohmann_json::nlohmann_json)
target_link_libraries(heed_recording PRIVATE ZLIB::ZLIB)
# MCAP protobuf messages: DescriptorPool + DynamicMessageFactory (Debian libprotobuf-dev)
pkg_check_modules(PROTOBUF REQUIRED IMPORTED_TARGET protobuf)
target_link_libraries(heed_recording PRIVATE PkgConfig::PROTOBUF)
target_include_directories(heed_recording PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(heed_recording PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Recording -> drive (docs/method.md M10): the topic map, one reader per role, the transform buffer
# they share, the conversion, drives written as recordings and the live node's role decoding.
add_library(heed_ingest
  src/ingest/topic_map.cc
  src/ingest/transform.cc
  src/ingest/sources.cc
  src/ingest/head_reader.cc
  src/ingest/image_head.cc
  src/ingest/geo.cc
  src/ingest/ego_reader.cc
  src/ingest/point_cloud.cc
  src/ingest/box_cloud_reader.cc
  src/ingest/objects_reader.cc
  src/ingest/to_drive.cc
  src/ingest/drive_folder_files.cc
  src/ingest/drive_recording.cc
  src/ingest/live_roles.cc
)
target_link_libraries(heed_ingest PUBLIC heed_recording heed_lib)
target_include_directories(heed_ingest PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(heed_ingest PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Head pose from driver-camera images (OpenCV DNN, dlib).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs dnn calib3d videoio)
find_package(dlib REQUIRED)
# The shipped face model is compiled in from data/headpose/face_model.json.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/headpose/face_model.json)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/headpose/face_model.json HEED_FACE_MODEL_JSON)
configure_file(cmake/default_face_model.cc.in ${CMAKE_CURRENT_BINARY_DIR}/default_face_model.cc @ONLY)
add_library(heed_headpose
  src/headpose/blazeface.cc
  src/headpose/estimator.cc
  src/headpose/eval.cc
  src/headpose/face_model_fit.cc
  src/headpose/landmarks.cc
  src/headpose/pose.cc
  src/headpose/sequence.cc
  src/perception/yolo.cc
  ${CMAKE_CURRENT_BINARY_DIR}/default_face_model.cc
)
target_link_libraries(heed_headpose PUBLIC heed_lib ${OpenCV_LIBS} dlib::dlib)
set_target_properties(heed_headpose PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(heed_headpose SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(heed_headpose PRIVATE HEED_SOURCE_ROOT="${CMAKE_CURRENT_SOURCE_DIR}")

# The live monitor (docs/method.md M11): rules engine and drive-folder replay, no ROS.
add_library(heed_monitor
  src/monitor/monitor.cc
  src/monitor/replay.cc
  src/monitor/dashboard.cc
)
# Debian's cpp-httplib is a compiled library (the HTTP client of the dashboard tests; the
# dashboard serves with a polling server of its own since issue #22).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(heed_monitor PUBLIC heed_lib PRIVATE PkgConfig::HTTPLIB)

# The one way in (issue #26): any input (drive folder, bag, MCAP, rosbag2 folder) into a drive and
# a drive into cases; analyze, report, monitor and ingest call it.
add_library(heed_pipeline
  src/pipeline/analyze_folder.cc
  src/pipeline/inputs.cc
  src/pipeline/replay_source.cc
  src/pipeline/study.cc
)
target_link_libraries(heed_pipeline PUBLIC heed_lib heed_recording heed_ingest heed_monitor)

# The command-line front end.
add_library(heed_cli
  src/cli/errors.cc
  src/cli/analyze.cc
  src/cli/cli.cc
  src/cli/demo.cc
  src/cli/eval.cc
  src/cli/report.cc
  src/cli/simulate.cc
  src/cli/track.cc
  src/cli/localise.cc
  src/cli/monitor.cc
  src/cli/recording.cc
  src/cli/fleet.cc
  src/cli/limits.cc
)
target_link_libraries(heed_cli PUBLIC heed_lib CLI11::CLI11 ${CMAKE_DL_LIBS})
target_link_libraries(heed_cli PUBLIC heed_monitor)
target_link_libraries(heed_cli PUBLIC heed_recording heed_ingest heed_pipeline)
# The live monitor as a ROS 1 node (docs/method.md M11, `heed monitor --ros`): the one library that
# links roscpp (Debian libroscpp-dev, libstd-msgs-dev, libdiagnostic-msgs-dev); the core
# libraries stay ROS-free. The per-message role decoding it uses is ROS-free (heed_ingest).
# roscpp is reached through src/ros/ros_io.cc only, compiled as C++17: Debian's generated
# message headers use std::allocator<void>::rebind, which C++20 removed.
add_library(heed_ros src/ros/monitor_node.cc src/ros/ros_io.cc)
set_source_files_properties(src/ros/ros_io.cc PROPERTIES COMPILE_OPTIONS "-std=c++17")
target_include_directories(heed_ros PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(heed_ros PUBLIC heed_monitor heed_ingest PRIVATE roscpp
  roscpp_serialization rostime cpp_common xmlrpcpp rosconsole boost_system)
target_link_libraries(heed_cli PUBLIC heed_ros)
add_executable(heed apps/heed_main.cc)
target_link_libraries(heed PRIVATE heed_cli)
# The OpenCV/dlib commands as a plugin that `heed headpose` loads (beside the executable).
add_library(heed_vision SHARED src/cli/headpose.cc src/cli/detect.cc src/cli/errors.cc
  src/cli/vision_plugin.cc src/cli/image_head_plugin.cc)
target_link_libraries(heed_vision PRIVATE heed_headpose CLI11::CLI11)
set_target_properties(heed_vision PROPERTIES CXX_VISIBILITY_PRESET hidden)
if(NOT HEED_TSAN)  # the TSan build checks the parallel analysis paths, not OpenCV's threads
  add_dependencies(heed heed_vision)
endif()

# `import heed` (issue #21): the pybind11 module _heed for Debian's /usr/bin/python3 and the
# package python/heed, both put in BUILD/python, where `heed fleet` (beside it) finds them. Not in
# the sanitizer builds: an instrumented module cannot load into Debian's uninstrumented Python.
if(NOT HEED_SANITIZE AND NOT HEED_TSAN AND NOT HEED_FUZZ)
  set(PYBIND11_FINDPYTHON ON)
  set(Python_EXECUTABLE /usr/bin/python3)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_heed MODULE NO_EXTRAS src/python/module.cc src/python/part.cc)
  target_link_libraries(_heed PRIVATE heed_pipeline ${CMAKE_DL_LIBS})
  set_target_properties(heed_pipeline heed_monitor PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(_heed PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(_heed PRIVATE HEED_VERSION="${PROJECT_VERSION}")
  set_target_properties(_heed PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
  add_custom_target(heed_python_package ALL
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/python/heed
            ${CMAKE_BINARY_DIR}/python/heed
    COMMENT "heed's Python package into ${CMAKE_BINARY_DIR}/python")
  add_dependencies(_heed heed_python_package)
  add_dependencies(heed _heed)
endif()

# Tools.
add_executable(heed_kmeans apps/heed_kmeans.cc)
target_link_libraries(heed_kmeans PRIVATE heed_lib)
# The live monitor's evaluation on scripted episodes (docs/evaluation.md, "Live monitor").
add_executable(heed_monitor_eval tools/monitor_eval.cc)
target_link_libraries(heed_monitor_eval PRIVATE heed_monitor)

if(HEED_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(heed_tests
    src/core/angles_test.cc
    src/core/config_file_test.cc
    src/core/csv_test.cc
    src/core/csv_parts_test.cc
    src/core/memory_test.cc
    src/core/geometry_test.cc
    src/core/time_test.cc
    src/attention/analysis_test.cc
    src/attention/cascade_test.cc
    src/attention/cases_test.cc
    src/attention/conditioning_test.cc
    src/attention/evidence_test.cc
    src/attention/fixations_test.cc
    src/attention/gaze_test.cc
    src/attention/kmeans_test.cc
    src/attention/metrics_test.cc
    src/io/drive_folder_test.cc
    src/io/drive_folder_writer_test.cc
    src/io/sites_test.cc
    src/io/boxes_test.cc
    src/io/model_json_test.cc
    src/io/output_dir_test.cc
    src/sim/study_test.cc
    src/sim/worlds_test.cc
    src/tracking/config_test.cc
    src/tracking/gmphd_test.cc
    src/tracking/kitti_test.cc
    src/tracking/metrics_test.cc
    src/perception/lidar_camera_test.cc
    src/perception/yolo_test.cc
    src/headpose/blazeface_test.cc
    src/headpose/estimator_test.cc
    src/headpose/landmarks_test.cc
    src/headpose/pose_test.cc
    src/cli/cli_test.cc
    src/monitor/monitor_test.cc
    fuzz/regressions_test.cc
    src/cli/recording_cli_test.cc
    src/cli/mcap_encodings_cli_test.cc
    src/cli/monitor_serve_test.cc
    src/cli/outputs_test.cc
    src/pipeline/pipeline_test.cc
    src/cli/limits_test.cc
  )
  target_link_libraries(heed_tests PRIVATE heed_cli heed_headpose GTest::gtest GTest::gtest_main)
  target_include_directories(heed_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(heed_tests PRIVATE
    HEED_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    HEED_BINARY="$<TARGET_FILE:heed>")
  add_dependencies(heed_tests heed)
  include(GoogleTest)
  gtest_discover_tests(heed_tests DISCOVERY_TIMEOUT 60)

  # The recording readers' tests (their own executable: quick to link while they change).
  add_executable(heed_recording_tests
    src/recording/bag_test.cc
    src/recording/recording_test.cc
    src/recording/schema_test.cc
    src/recording/decode_test.cc
    src/recording/golden_test.cc
    src/recording/field_reader_test.cc
    src/recording/mcap_test.cc
    src/recording/mcap_conformance_test.cc
    src/recording/mcap_overlap_test.cc
    src/recording/json_message_test.cc
    src/recording/protobuf_message_test.cc
  )
  target_link_libraries(heed_recording_tests PRIVATE heed_recording GTest::gtest GTest::gtest_main
    PkgConfig::PROTOBUF PkgConfig::ZSTD nlohmann_json::nlohmann_json)
  target_include_directories(heed_recording_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(heed_recording_tests PRIVATE
    HEED_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    HEED_BINARY="$<TARGET_FILE:heed>")
  add_dependencies(heed_recording_tests heed)
  gtest_discover_tests(heed_recording_tests DISCOVERY_TIMEOUT 60)
  target_sources(heed_recording_tests PRIVATE src/cli/hostile_input_test.cc)
  # The ingest layer's tests (recording -> drive, topic map, roles, drives written as recordings).
  add_executable(heed_ingest_tests
    src/ingest/topic_map_test.cc
    src/ingest/transform_test.cc
    src/ingest/to_drive_test.cc
    src/ingest/box_cloud_test.cc
    src/ingest/live_roles_test.cc
  )
  target_link_libraries(heed_ingest_tests PRIVATE heed_ingest GTest::gtest GTest::gtest_main)
  target_include_directories(heed_ingest_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(heed_ingest_tests PRIVATE
    HEED_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    HEED_BINARY="$<TARGET_FILE:heed>")
  add_dependencies(heed_ingest_tests heed)
  gtest_discover_tests(heed_ingest_tests DISCOVERY_TIMEOUT 60)

  # The parallel paths under ThreadSanitizer (preset `tsan`): the CSV reader, the drive-folder
  # readers that parse in parts on several threads, and `heed analyze`/`track` end to end (the
  # heed binary is the TSan one). Without OpenCV, so that the build stays small.
  if(HEED_TSAN)
    add_executable(heed_tsan_tests
      src/core/csv_test.cc
      src/core/memory_test.cc
      src/io/drive_folder_test.cc
      src/cli/cli_test.cc
      src/cli/monitor_serve_test.cc
    )
    target_link_libraries(heed_tsan_tests PRIVATE heed_cli GTest::gtest GTest::gtest_main)
    target_include_directories(heed_tsan_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(heed_tsan_tests PRIVATE
      HEED_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
      HEED_BINARY="$<TARGET_FILE:heed>")
    add_dependencies(heed_tsan_tests heed)
    gtest_discover_tests(heed_tsan_tests DISCOVERY_TIMEOUT 60)
  endif()

  find_program(SYSTEM_PYTHON3 /usr/bin/python3)
  add_test(NAME kmeans_matches_sklearn
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_kmeans_sklearn.py
            --heed-kmeans $<TARGET_FILE:heed_kmeans>)
  # The main binary stays light: OpenCV and dlib come only with the vision plugin.
  add_test(NAME heed_binary_links_no_opencv
    COMMAND sh -c "! ldd $<TARGET_FILE:heed> | grep -E 'opencv|dlib'")
  add_test(NAME report_in_browser
    COMMAND sh -c "rm -rf report_check && $<TARGET_FILE:heed> demo -q --out report_check >/dev/null && node ${CMAKE_CURRENT_SOURCE_DIR}/tools/browser/check_report.mjs report_check/report.html --drivers 7 --screenshot ${CMAKE_CURRENT_BINARY_DIR}/report-first-screen.png"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # The live monitor's dashboard in headless Chromium during a --realtime replay (~25 s).
  add_test(NAME monitor_dashboard_in_browser
    COMMAND node ${CMAKE_CURRENT_SOURCE_DIR}/tools/browser/check_dashboard.mjs
            --heed $<TARGET_FILE:heed> --screenshot ${CMAKE_CURRENT_BINARY_DIR}/dashboard.png)
  set_tests_properties(monitor_dashboard_in_browser PROPERTIES TIMEOUT 120)
  # `heed monitor --ros` against a real rosmaster on a free loopback port (~20 s each; fails,
  # never skips, without rosmaster/rosbag/rospy): the live events equal the replay's, and the
  # node survives a master restart (tools/check_ros_monitor.py).
  foreach(ros_case replay restart)
    add_test(NAME monitor_ros_live_${ros_case}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_ros_monitor.py
              --heed $<TARGET_FILE:heed> --work ${CMAKE_CURRENT_BINARY_DIR}/ros_live_${ros_case}
              --case ${ros_case})
    set_tests_properties(monitor_ros_live_${ros_case} PROPERTIES TIMEOUT 90)
  endforeach()
  add_test(NAME analyze_matches_numpy_reference
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_reference.py
            --heed $<TARGET_FILE:heed> --work ${CMAKE_CURRENT_BINARY_DIR}/reference_check
            --seeds 1,2,3,4)
  # The blind world generators (tools/blind_worlds, held out from all tuning) still write
  # studies both methods read, with every lap labelled (~60 s).
  add_test(NAME blind_worlds_readable
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/blind_worlds/check_readable.py
            --heed $<TARGET_FILE:heed> --work ${CMAKE_CURRENT_BINARY_DIR}/blind_worlds_check)
  set_tests_properties(blind_worlds_readable PROPERTIES TIMEOUT 300)
  # `import heed` and `heed fleet` on a real Dask cluster (issue #21; pytest with Debian's
  # /usr/bin/python3, python3-pytest, python3-distributed): the module against `heed analyze`
  # (~15 s), the fleet with a dask-scheduler and two workers on 127.0.0.1 (~60 s).
  if(TARGET _heed)
    foreach(py_case module fleet)
      add_test(NAME python_${py_case}
        COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                ${CMAKE_CURRENT_SOURCE_DIR}/python/tests/test_${py_case}.py)
      set_tests_properties(python_${py_case} PROPERTIES TIMEOUT 300 ENVIRONMENT
        "PYTHONPATH=${CMAKE_BINARY_DIR}/python;HEED_BINARY=$<TARGET_FILE:heed>;HEED_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}")
    endforeach()
  endif()
  # analyze / ingest / monitor / report byte for byte as data/golden/outputs.sha256 records them
  # (simulated folders, bags, MCAP and the shared real bags; ~10 s): a refactor keeps them. The
  # release build only: the sanitizer builds' code generation moves the last digits of K-Means.
  if(CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT HEED_SANITIZE)
    add_test(NAME golden_outputs_unchanged
      COMMAND sh -c "${CMAKE_CURRENT_SOURCE_DIR}/tools/golden/outputs.sh $<TARGET_FILE:heed> ${CMAKE_CURRENT_SOURCE_DIR}/../shared/data | diff -u ${CMAKE_CURRENT_SOURCE_DIR}/data/golden/outputs.sha256 -")
    set_tests_properties(golden_outputs_unchanged PROPERTIES TIMEOUT 300)
  endif()
endif()

if(HEED_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(heed_bench bench/attention_bench.cc bench/tracking_bench.cc
    bench/recording_bench.cc)
  target_link_libraries(heed_bench PRIVATE heed_lib heed_recording benchmark::benchmark)
  # ROS 1 bag readers compared in one run: heed's against Debian's rosbag_storage (the official
  # C++ reader, librosbag-storage-dev), only here, never in the heed binary.
  add_executable(heed_bag_bench bench/bag_bench.cc)
  target_include_directories(heed_bag_bench PRIVATE /usr/include/pluginlib
    /usr/include/class_loader /usr/include/rcpputils /usr/include/rcutils
    /usr/include/ament_index_cpp)
  target_link_libraries(heed_bag_bench PRIVATE heed_recording rosbag_storage
    roscpp_serialization rostime cpp_common boost_filesystem console_bridge class_loader)
  target_compile_definitions(heed_bag_bench PRIVATE HEED_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  # MCAP read throughput (docs/benchmarks.md, "MCAP").
  target_sources(heed_bench PRIVATE bench/mcap_bench.cc)
  target_link_libraries(heed_bench PRIVATE heed_recording)
  # The minimal dlib + solvePnP pipeline that bench/headpose_bench.sh compares heed with.
  add_executable(heed_headpose_minimal bench/headpose_minimal.cc)
  target_link_libraries(heed_headpose_minimal PRIVATE ${OpenCV_LIBS} dlib::dlib)
  target_include_directories(heed_headpose_minimal SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()

if(HEED_FUZZ)
  enable_testing()
  add_subdirectory(fuzz)
endif()
