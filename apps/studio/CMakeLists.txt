# mien-studio: the interactive desktop app (Dear ImGui + GLFW + OpenGL 3.3 core, GL through epoxy).
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
pkg_check_modules(GLFW REQUIRED IMPORTED_TARGET glfw3)
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
# The 3D view's decimated head while it moves (FaceGeometry::lod_tris): Debian libmeshoptimizer-dev.
find_package(meshoptimizer CONFIG REQUIRED)

# Everything but main.cpp and the GL renderer: state, panels, session, script; testable headless.
add_library(mien_studio_ui STATIC
  app_state.cpp panels.cpp session.cpp session_parse.cpp script.cpp script_parse.cpp image_compare.cpp redraw.cpp
  timeline.cpp timeline_panel.cpp photo_panel.cpp character_panel.cpp character_cache.cpp face_geometry.cpp)
target_include_directories(mien_studio_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mien_studio_ui PUBLIC mien::core mien::import mien::landmarks PkgConfig::IMGUI
                      PRIVATE meshoptimizer::meshoptimizer)

add_executable(mien-studio main.cpp renderer.cpp compositor.cpp present_x11.cpp sanitizer_gl.cpp)
target_link_libraries(mien-studio PRIVATE mien_studio_ui PkgConfig::GLFW PkgConfig::EPOXY CLI11::CLI11)

if(MIEN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_executable(mien_studio_tests tests/studio_test.cpp tests/posing_test.cpp tests/redraw_test.cpp tests/session_test.cpp tests/timeline_test.cpp tests/photo_test.cpp
                 tests/character_test.cpp tests/face_geometry_test.cpp tests/stroke_test.cpp)
  target_link_libraries(mien_studio_tests PRIVATE mien_studio_ui GTest::gtest GTest::gtest_main)
  target_compile_definitions(mien_studio_tests PRIVATE MIEN_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                             MIEN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             MIEN_STUDIO_TEST_DB="${CMAKE_BINARY_DIR}/studio-test.db")
  gtest_discover_tests(mien_studio_tests TEST_PREFIX "studio." DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

  # End-to-end: the real binary under a virtual X server (Mesa llvmpipe), real input events.
  foreach(name drag library smile smirk camera dialog moved_build photo character)
    add_test(NAME studio_e2e_${name}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/e2e.sh ${name} $<TARGET_FILE:mien-studio>
                     ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/studio-e2e $<TARGET_FILE:mien>)
    set_tests_properties(studio_e2e_${name} PROPERTIES TIMEOUT 600)
  endforeach()
  # The timeline (issue 11): keys, playback, scrubbing, export; checked against `mien animate`.
  add_test(NAME studio_e2e_timeline
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/e2e_timeline.sh $<TARGET_FILE:mien-studio> $<TARGET_FILE:mien>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/studio-e2e)
  set_tests_properties(studio_e2e_timeline PROPERTIES TIMEOUT 600)
endif()

# The naive reference frame the studio is measured against (bench/studio_vs_naive.sh, issue 14).
if(MIEN_BUILD_BENCH)
  add_executable(mien_naive_frame ${PROJECT_SOURCE_DIR}/bench/naive_frame/naive_frame.cpp)
  target_link_libraries(mien_naive_frame PRIVATE mien::core PkgConfig::IMGUI PkgConfig::GLFW PkgConfig::EPOXY CLI11::CLI11)
endif()
