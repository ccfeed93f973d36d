# libFuzzer targets, one per reader (clang only; scripts/fuzz configures and runs them).
# Each harness links only the sources its reader needs, so the fuzz build stays a few minutes.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MIEN_BUILD_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
endif()

set(MIEN_FUZZ_SAN -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
set(S ${PROJECT_SOURCE_DIR}/src/mien)

# The readers: text formats, gzip, the float32 vertex file.
add_library(mien_fuzz_io STATIC ${S}/io/file.cpp ${S}/io/obj.cpp ${S}/io/livelink.cpp ${S}/io/portrait_csv.cpp
            ${S}/io/layout.cpp ${S}/io/gltf.cpp)
# The database and what a loaded database runs (sections, PCA projection, KD-tree and IVF search).
add_library(mien_fuzz_db STATIC ${S}/database/database.cpp ${S}/pca/pca.cpp ${S}/propagation/propagation.cpp
            ${S}/library/library.cpp ${S}/search/search.cpp ${S}/search/ivf.cpp ${S}/mocap/frames.cpp ${S}/facekit/facekit.cpp)
# The studio's file formats, without the studio (no GL, no ImGui).
add_library(mien_fuzz_studio STATIC ${PROJECT_SOURCE_DIR}/apps/studio/session_parse.cpp
            ${PROJECT_SOURCE_DIR}/apps/studio/script_parse.cpp ${S}/anim/anim.cpp)
target_include_directories(mien_fuzz_studio PUBLIC ${PROJECT_SOURCE_DIR}/apps/studio)
# The whole core (the mesh import reaches most of it: characters, fitting) and the readers kept
# out of it. tinygltf and stb are compiled here from their headers, with the instrumentation:
# the system's libtinygltf and libstb would be blind spots to the fuzzer and to ASan. assimp
# stays the system library (uninstrumented): only mien's side of it is covered.
add_library(mien_fuzz_core STATIC ${MIEN_CORE_SOURCES})
add_library(mien_fuzz_import STATIC ${S}/import/import.cpp ${S}/import/ply.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tinygltf_impl.cpp)
target_include_directories(mien_fuzz_import PRIVATE ${STB_INCLUDE_DIRS})
target_link_libraries(mien_fuzz_import PUBLIC mien_fuzz_core mien_fuzz_image assimp::assimp)
# Keys on a timeline and the KEYS.json reader (arkit_index lives with the glTF export, which colours
# the kit as the studio does: facekit/appearance.cpp).
add_library(mien_fuzz_anim STATIC ${S}/anim/anim.cpp ${S}/anim/export.cpp ${S}/anim/keys_json.cpp ${S}/facekit/appearance.cpp)
target_link_libraries(mien_fuzz_anim PUBLIC mien_fuzz_db)
add_library(mien_fuzz_image STATIC ${S}/landmarks/image_io.cpp ${S}/landmarks/exif.cpp ${CMAKE_CURRENT_SOURCE_DIR}/stb_impl.cpp)
# stb_image's JPEG bit reader (Debian's stb, stbi__grow_buffer_unsafe) shifts a 32-bit buffer by
# 33 on some corrupt entropy data: found by fuzz_image on 2026-12-20, upstream's code, not
# mien's. That one check is off for stb's own code so the smoke run keeps finding mien's bugs
# (docs/RELIABILITY.md); x86 masks the shift count, so the decoder reads garbage bits, and the
# corrupt image fails or decodes to noise.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/stb_impl.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=shift-exponent)
target_include_directories(mien_fuzz_image PRIVATE ${STB_INCLUDE_DIRS})
# image_io.cpp skips the PNG chunk CRC check under this (the fuzzer cannot forge CRCs).
target_compile_definitions(mien_fuzz_image PRIVATE FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
target_link_libraries(mien_fuzz_image PUBLIC mien_fuzz_io)
foreach(lib mien_fuzz_io mien_fuzz_db mien_fuzz_studio mien_fuzz_core mien_fuzz_import mien_fuzz_anim mien_fuzz_image)
  target_include_directories(${lib} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${MIEN_FUZZ_SAN})
  target_link_libraries(${lib} PUBLIC Eigen3::Eigen nanoflann::nanoflann ZLIB::ZLIB nlohmann_json::nlohmann_json
                        Threads::Threads)
endforeach()
target_link_libraries(mien_fuzz_db PUBLIC mien_fuzz_io)
target_link_libraries(mien_fuzz_studio PUBLIC mien_fuzz_db)

set(MIEN_FUZZ_TARGETS)
function(mien_fuzz name lib)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${MIEN_FUZZ_SAN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${MIEN_FUZZ_SAN})
  target_link_libraries(${name} PRIVATE ${lib})
  set(MIEN_FUZZ_TARGETS ${MIEN_FUZZ_TARGETS} ${name} PARENT_SCOPE)
endfunction()
mien_fuzz(fuzz_obj mien_fuzz_io)
mien_fuzz(fuzz_obj_gz mien_fuzz_io)
mien_fuzz(fuzz_livelink mien_fuzz_io)
mien_fuzz(fuzz_portrait_csv mien_fuzz_io)
mien_fuzz(fuzz_layout mien_fuzz_io)
mien_fuzz(fuzz_vertices_f32 mien_fuzz_io)
mien_fuzz(fuzz_gltf mien_fuzz_io)
mien_fuzz(fuzz_database mien_fuzz_db)
mien_fuzz(fuzz_session mien_fuzz_studio)
mien_fuzz(fuzz_script mien_fuzz_studio)
mien_fuzz(fuzz_import mien_fuzz_import)
mien_fuzz(fuzz_keys mien_fuzz_anim)
mien_fuzz(fuzz_image mien_fuzz_image)
mien_fuzz(fuzz_exif mien_fuzz_image)

# Seed corpora from the default data (face kit, takes, layouts): a plain sanitized program.
add_executable(fuzz_seeds ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.cpp)
target_compile_options(fuzz_seeds PRIVATE ${MIEN_FUZZ_SAN})
target_link_options(fuzz_seeds PRIVATE -fsanitize=fuzzer-no-link ${MIEN_FUZZ_SAN})
target_include_directories(fuzz_seeds PRIVATE ${STB_INCLUDE_DIRS})
target_link_libraries(fuzz_seeds PRIVATE mien_fuzz_studio mien_fuzz_image)

add_custom_target(mien_fuzz DEPENDS ${MIEN_FUZZ_TARGETS} fuzz_seeds)
