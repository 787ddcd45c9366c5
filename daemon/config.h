// facemorphd's configuration: a file of `key = value` lines ('#' starts a comment; the default
// file /etc/facemorph/facemorphd.conf documents every key with its default) and command-line
// overrides (facemorphd --sensor, --state-dir, --socket, or -o key=value for any key).
// Unknown keys and bad values are errors naming the line, never silently ignored.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "drivers/leds/led_config.h"
#include <string_view>
#include <vector>

#include "algo/core/result.h"

namespace fm::daemon {

inline constexpr const char* kDefaultConfigPath = "/etc/facemorph/facemorphd.conf";

struct DaemonConfig {
  std::string sensor = "auto";                        // replay:DIR | oni:FILE | freenect[:SERIAL] | openni2[:URI] | auto[:SERIAL]
  std::string intrinsics;                             // "" = the recording's or the defaults; else a calibration file
  std::string state_dir = "/var/lib/facemorph";       // database, meshes, backups
  std::string socket = "/run/facemorph/facemorphd.sock";
  std::uint32_t socket_mode = 0660;
  std::string socket_group = "facemorph";             // group of the socket file ("" = the daemon's)
  std::string user_group = "facemorph";               // may enrol and scan; sees only the users it owns
  std::string admin_group = "facemorph-admin";        // may do everything (so may root)
  int max_clients = 64;                                // x client_output_limit_bytes: the clients' worst-case memory
  double client_idle_timeout_s = 300.0;
  double client_request_timeout_s = 10.0;             // a request line started must end this soon
  int state_min_free_mb = 64;                          // less free in state_dir: no new scan (status says so)
  std::uint32_t client_output_limit_bytes = 2u << 20;  // a client that reads slower is disconnected
  int scan_frames = 150;                               // frames from the first fused one: the protocol's turn, 5 s
  double head_wait_s = 20.0;                           // no head fused this long after scan.start: timeout
  double sensor_timeout_s = 2.0;                       // no frame this long while capturing: sensor lost
  std::string hotplug = "on";                          // on: libusb hot-plug opens a live sensor when plugged in | off
  double replay_rate_hz = 30.0;                        // replay pacing; 0 = as fast as the pipeline takes frames
  int frame_ring = 4;                                  // frame buffers between the sensor and the worker
  int worker_nice = 5;                                 // the scan pipeline's thread: this much below the loop
  std::string head_finder = "pose";                    // pose | roi
  std::string shape_model;                             // "" = the installed default (scan/model_files.h)
  std::string pose_model;                              // likewise
  std::string geodesic = "exact";                      // exact | dijkstra
  double lambda_nose = 0.0;                            // AB; 0 = the measurement's default
  double lambda_chin = 0.0;
  std::string log_level = "info";                      // error | warning | notice | info | debug
  LedConfig leds;                                      // leds, led_chip, led_lines (drivers/leds/led_config.h)
  std::string profile_json;                            // "" = none; else written at exit (memory, latencies)
};

// One setting by its key, from text. Errors: kInvalidArgument naming the key and the value.
Status apply_setting(DaemonConfig& cfg, std::string_view key, std::string_view value);

// Parses a configuration file's text over `cfg` (keys absent keep their values). Errors name
// `origin` and the line number.
Status parse_config(std::string_view text, std::string_view origin, DaemonConfig& cfg);

// Reads and parses `path` over `cfg`. If `required` is false and the file does not exist, cfg is
// left as it is (the built-in defaults). Errors: kIo (unreadable), those of parse_config.
Status load_config_file(const std::filesystem::path& path, bool required, DaemonConfig& cfg);

// Every key, in the documented order.
std::vector<std::string> config_keys();

// The value of `key` in `cfg` as the file would hold it ("" for an empty string).
std::string config_value(const DaemonConfig& cfg, std::string_view key);

}  // namespace fm::daemon
