// Per-pixel ground-truth labels of simulated frames (issue 6, point 5): what surface a depth
// pixel shows, for measuring head-pose estimation and face segmentation against the truth.
#pragma once

#include <cstdint>

namespace fm::sim {

// Values are stable: they are written as such in groundtruth/labels/NNNN.pgm.
//  kBackground: no surface, or the room (the wall);
//  kFace, kNeck, kHair, kTorso: the person in front of the sensor (template_vertex_regions()
//    in head_generator.h says where one region ends and the next begins); kHair is the hair
//    cap of the room scene and the scalp under it (bald in the clean scene, still kHair);
//  kOther: foreign objects (chair, a second person, a hand).
enum class PixelLabel : std::uint8_t { kBackground = 0, kFace = 1, kNeck = 2, kHair = 3, kTorso = 4, kOther = 5 };

inline constexpr int kNumPixelLabels = 6;

}  // namespace fm::sim
