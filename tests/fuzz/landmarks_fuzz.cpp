// Landmark files (storage/files/landmarks_json.h parse_landmarks_json). Accepted landmarks are
// finite and come back bit for bit through landmarks_to_json().
#include <cstring>

#include "storage/files/landmarks_json.h"
#include "tests/fuzz/fuzz_target.h"

FM_FUZZ_TARGET(landmarks) {
  using namespace fm;
  const Result<FaceLandmarks> lm = parse_landmarks_json(fuzz::as_text(data, size));
  if (!lm) {
    FM_FUZZ_CHECK(fuzz::one_line(lm.error().message) && lm.error().message.rfind("landmarks: ", 0) == 0);
    return 0;
  }
  const Vec3* points[] = {&lm->left_eye, &lm->right_eye, &lm->nose_tip, &lm->chin};
  for (const Vec3* p : points) FM_FUZZ_CHECK(p->allFinite());
  const Result<FaceLandmarks> again = parse_landmarks_json(landmarks_to_json(*lm));
  FM_FUZZ_CHECK(again.ok());
  const Vec3* back[] = {&again->left_eye, &again->right_eye, &again->nose_tip, &again->chin};
  for (int i = 0; i < 4; ++i) FM_FUZZ_CHECK(std::memcmp(points[i]->data(), back[i]->data(), 3 * sizeof(double)) == 0);
  return 0;
}
