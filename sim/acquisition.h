// The paper's acquisition protocol, simulated: the sensor is fixed at 0.7-1.0 m, slightly below
// face height and tilted up so that the region under the chin is seen; the person turns the
// head slowly to the left, then to the right (default yaw +-40 deg over 5 s, 150 frames at
// 30 Hz) with a little pitch, roll and sway. The head turns about the neck; the shoulders stay
// still and the neck between them twists (linear blend of the two rigid motions).
//
// Clutter (issue 6, point 5; all off by default, and with all of it off the output is the same
// bytes as before it existed): a hair cap, a chair back behind the shoulders, a second person
// further back, a hand passing in front of the face, empty frames at the start, a faster turn.
// Every pixel of every frame also gets a ground-truth label (sim/labels.h) of the noiseless
// scene: the head by template_vertex_regions() (a head of another topology, e.g. a user's PLY,
// is kFace throughout), the hair cap kHair, the wall kBackground, chair, second person and
// hand kOther.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "algo/mesh/tri_mesh.h"
#include "sim/kinect_simulator.h"

namespace fm::sim {

struct ClutterParams {
  // A hair cap over the kHair region of a generated head: 3-15 mm out from the scalp (smooth
  // seeded noise), with missing patches; seen by the Kinect model as hair (SurfaceMaterial).
  bool hair = false;
  bool chair = false;          // a chair back (0.45 x 0.5 x 0.1 m) behind the shoulders, top at shoulder height
  bool second_person = false;  // another generated head 0.9 m behind and 0.4 m to one side, turning slowly
  // Frames [hand_first, hand_last] (inclusive): a hand (an 18 x 9 x 3 cm ellipsoid) passes
  // 0.22 m in front of the face, from the image's one side to the other. None if hand_first < 0.
  int hand_first = -1, hand_last = -1;
  // The first empty_frames frames show nobody (no head, no hair cap); the room (wall, chair,
  // second person) stays, and so does the hand if its frames fall there. Their ground-truth pose is the first real
  // frame's; the turn runs over the remaining frames.
  int empty_frames = 0;

  bool hand_in(int frame) const noexcept { return hand_first >= 0 && frame >= hand_first && frame <= hand_last; }
  bool person_in(int frame) const noexcept { return frame >= empty_frames; }
};

struct AcquisitionParams {
  int frames = 150;
  double fps = 30.0;
  double yaw_deg = 40.0;          // amplitude of the turn, each side
  double pitch_deg = 4.0;         // nodding amplitude
  double roll_deg = 2.0;
  double sway_m = 0.008;          // translation amplitude of the head
  double distance_m = 0.8;        // horizontal distance from the sensor to the nose tip
  double sensor_below_m = 0.15;   // sensor height below the nose tip; it is tilted up to the face
  bool wall = true;               // a wall 0.6 m behind the head
  std::uint64_t seed = 1;         // noise, and the small random phase of pitch/roll/sway
  double start_phase = 0.0;       // where in the left-right cycle the session starts (0..1): a start pose
  double turn_speed = 1.0;        // left-right cycles over the session (the phase advances this much faster)
  double wall_behind_m = 0.75;    // the wall's distance behind the nose tip
  ClutterParams clutter{};
};

// Poses of one session. World frame = head frame at rest (+y up, +z out of the face).
struct Trajectory {
  Eigen::Isometry3d T_cam_world;                 // fixed sensor
  std::vector<Eigen::Isometry3d> T_world_head;   // per frame
  std::vector<double> time_s;

  Eigen::Isometry3d T_cam_head(std::size_t frame) const { return T_cam_world * T_world_head[frame]; }
};

Trajectory make_trajectory(const AcquisitionParams& p, const FaceLandmarks& lm);

// What a head carries beyond its skin (the foreign heads of sim/foreign_head.h): an object worn
// rigidly with the head (glasses frames: rendered, labelled kOther, not part of the true head)
// and the head faces the sensor sees as hair (a beard: SurfaceMaterial::kHair, depth lost in
// patches, noisier where seen). Empty: none, and the frames are the same bytes as without.
struct HeadExtras {
  TriMesh worn;                          // head frame, metres
  std::vector<std::uint8_t> hair_face;   // per head face: 1 = seen as hair; empty = none
};

// Renders the frames of a session, reusing its buffers (no allocation after construction).
class SessionRenderer {
 public:
  // Borrows head (metres, head frame) for its lifetime.
  SessionRenderer(const TriMesh& head, const FaceLandmarks& lm, const AcquisitionParams& acq,
                  const KinectParams& kinect, const HeadExtras& extras = {});

  const Trajectory& trajectory() const noexcept { return traj_; }
  int num_frames() const noexcept { return static_cast<int>(traj_.time_s.size()); }
  // Fills raw (width*height) with frame i; labels() then holds its ground-truth labels.
  void render(int frame, std::span<std::uint16_t> raw);
  const KinectSimulator& simulator() const noexcept { return sim_; }
  std::span<const PixelLabel> labels() const noexcept { return sim_.labels(); }
  // Per face of the head mesh: its region (the majority of its vertices' regions).
  std::span<const PixelLabel> head_face_labels() const noexcept { return head_face_labels_; }
  // Faces of the hair cap (empty without clutter.hair); they index hair vertices of the head.
  std::span<const Face> hair_faces() const noexcept { return hair_faces_; }

 private:
  // A rigid prop: rest vertices in the world frame, posed into the camera frame per frame.
  struct Prop {
    TriMesh mesh;
    std::vector<Vec3> cam;
  };
  void pose_head(int frame);
  void build_hair(const FaceLandmarks& lm);
  void build_props(const FaceLandmarks& lm);
  void pose_prop(Prop& prop, const Eigen::Isometry3d& T_world_prop);

  const TriMesh& head_;
  AcquisitionParams acq_;
  Trajectory traj_;
  std::vector<double> weight_;     // per vertex: 1 moves with the head, 0 stays with the torso
  std::vector<Vec3> head_cam_;     // posed head, camera frame
  std::vector<PixelLabel> head_face_labels_;
  // With a beard (HeadExtras::hair_face): the head's faces split into skin and hair, with labels.
  std::vector<Face> skin_faces_, beard_faces_;
  std::vector<PixelLabel> skin_labels_, beard_labels_;
  Prop worn_;
  std::vector<Vec3> wall_cam_;
  std::vector<Face> wall_faces_;
  std::vector<Vec3> hair_rest_;    // per head vertex (only hair vertices used): the cap, head frame
  std::vector<VertexId> hair_vertices_;
  std::vector<Face> hair_faces_;
  std::vector<Vec3> hair_cam_;
  Prop chair_, other_, hand_;
  Eigen::Isometry3d T_world_chair_ = Eigen::Isometry3d::Identity();
  Vec3 other_offset_ = Vec3::Zero(), hand_start_ = Vec3::Zero(), hand_end_ = Vec3::Zero();
  double other_phase_ = 0.0;
  KinectSimulator sim_;
};

}  // namespace fm::sim
