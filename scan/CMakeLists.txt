# scan/: the one scan pipeline the CLI and the daemon share (issue 15): a session fed frame by
# frame (reconstruction, surface, landmarks, trust, measurements), the model files it needs and
# the JSON of its results. Above algo/ (it reads the clock for stage timings), below tools and daemon.
add_library(fm_scan scan_session.cpp scan_trust.cpp scan_json.cpp model_files.cpp)
fm_unity(fm_scan)
target_link_libraries(fm_scan
  PUBLIC fm_algo_recon fm_algo_pose fm_algo_surface fm_algo_ssm fm_algo_features nlohmann_json::nlohmann_json
  PRIVATE fm_storage_files fm_warnings)
