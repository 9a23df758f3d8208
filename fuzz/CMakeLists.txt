# libFuzzer targets, one per parser (configure preset `fuzz`: clang, HEED_FUZZ=ON). Each links the
# instrumented library; bench/fuzz.sh runs them, the ctest `fuzz_smoke` runs each briefly.
set(HEED_FUZZ_SMOKE_RUNS 2000 CACHE STRING "Inputs per target in the fuzz_smoke test (fixed seed)")
set(HEED_FUZZ_TARGETS
  head_csv objects_csv ego_csv drive_folder drive_yaml sites_geojson model_json tracker_yaml
  boxes_csv kitti_calib kitti_labels kitti_velodyne face_model
  ros1_bag mcap ros1_decode cdr_decode msg_schema topic_map)

# The face model parser lives with the OpenCV pose code: only that file, not all of headpose.
add_library(heed_fuzz_pose STATIC ${PROJECT_SOURCE_DIR}/src/headpose/pose.cc
  ${PROJECT_BINARY_DIR}/default_face_model.cc)
target_link_libraries(heed_fuzz_pose PUBLIC heed_lib ${OpenCV_LIBS})
target_include_directories(heed_fuzz_pose SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

foreach(name IN LISTS HEED_FUZZ_TARGETS)
  add_executable(${name}_fuzz ${name}_fuzz.cc)
  target_include_directories(${name}_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  if(name STREQUAL "face_model")
    target_link_libraries(${name}_fuzz PRIVATE heed_fuzz_pose)
  elseif(name STREQUAL "topic_map")
    target_link_libraries(${name}_fuzz PRIVATE heed_ingest)
  elseif(name MATCHES "^(ros1_bag|mcap|ros1_decode|cdr_decode|msg_schema)$")
    target_link_libraries(${name}_fuzz PRIVATE heed_recording)
  elseif(name STREQUAL "drive_folder")  # pipeline::AnalyzeDriveFolder
    target_link_libraries(${name}_fuzz PRIVATE heed_pipeline)
  else()
    target_link_libraries(${name}_fuzz PRIVATE heed_lib)
  endif()
endforeach()
add_custom_target(heed_fuzz_all)
list(TRANSFORM HEED_FUZZ_TARGETS APPEND _fuzz OUTPUT_VARIABLE HEED_FUZZ_BINARIES)
add_dependencies(heed_fuzz_all ${HEED_FUZZ_BINARIES})

# Each target 2 000 inputs with seed 1 (reproducible) after its seeds (generated from
# ../shared/data and the tests' files, plus the
# hand-written ones in fuzz/corpus/) and its regressions: any crash fails the test.
add_test(NAME fuzz_smoke
  COMMAND ${PROJECT_SOURCE_DIR}/bench/fuzz.sh --no-build --build-dir ${PROJECT_BINARY_DIR}
          --runs ${HEED_FUZZ_SMOKE_RUNS} --seed 1 0)
set_tests_properties(fuzz_smoke PROPERTIES TIMEOUT 600)
