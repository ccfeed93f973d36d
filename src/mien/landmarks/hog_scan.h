// dlib's HOG face scan, in a file of its own (hog_scan.cpp): compiled for AVX2 when the build host
// runs it (CMakeLists.txt, MIEN_AVX2), and with no Eigen in it, so that Eigen's heap alignment
// stays the same in every file (Eigen 3.4 built for AVX allocates 32-byte aligned blocks that a
// file built without frees wrongly: a crash measured, docs/PHOTO.md, Session 21b). Included by
// landmarks.cpp alone.
#pragma once

#include <dlib/image_processing/frontal_face_detector.h>

#include <vector>

namespace mien {

/// The faces (and, with threshold < 0, near misses) `detector` finds in `img` at upsample 0.
std::vector<dlib::rect_detection> hog_scan(dlib::frontal_face_detector& detector, const dlib::array2d<unsigned char>& img,
                                           double threshold);
/// The boxes of the faces `detector` finds in `img` (its threshold), as `detector(img, 0)`.
std::vector<dlib::rectangle> hog_boxes(dlib::frontal_face_detector& detector, const dlib::array2d<unsigned char>& img);

}  // namespace mien
