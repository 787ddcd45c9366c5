# storage/files: file formats (PLY meshes, landmark JSON, PNG previews, atomic writes).
# SQLite storage comes with the daemon.
add_library(fm_storage_files files/ply.cpp files/landmarks_json.cpp files/atomic_write.cpp files/png_image.cpp
  files/shape_model_file.cpp files/pgm_image.cpp files/face_model_file.cpp)
target_link_libraries(fm_storage_files PUBLIC fm_algo_mesh fm_algo_ssm fm_algo_pose PRIVATE nlohmann_json::nlohmann_json PNG::PNG fm_warnings)
