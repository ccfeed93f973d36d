// dlib's HOG face scan (hog_scan.h): its features and filters run 8 floats wide with AVX2.
#include "mien/landmarks/hog_scan.h"

namespace mien {

std::vector<dlib::rect_detection> hog_scan(dlib::frontal_face_detector& detector, const dlib::array2d<unsigned char>& img,
                                           double threshold) {
  std::vector<dlib::rect_detection> found;
  detector(img, found, threshold);
  return found;
}

std::vector<dlib::rectangle> hog_boxes(dlib::frontal_face_detector& detector, const dlib::array2d<unsigned char>& img) {
  return detector(img, 0);
}

}  // namespace mien
