# storage/files: file formats (PLY meshes, landmark JSON, PNG previews, atomic writes).
add_library(fm_storage_files files/ply.cpp files/landmarks_json.cpp files/atomic_write.cpp files/png_image.cpp
  files/shape_model_file.cpp files/pgm_image.cpp files/face_model_file.cpp)
target_link_libraries(fm_storage_files PUBLIC fm_algo_mesh fm_algo_ssm fm_algo_pose PRIVATE nlohmann_json::nlohmann_json PNG::PNG fm_warnings)

# storage: the daemon's MeasurementStore (SQLite C API) and its content-addressed scan files.
# sqlite3.h is included only by storage/*.cpp and the internal sqlite_util.h (STYLE G11/G13).
add_library(fm_storage measurement_store.cpp store_records.cpp migrations.cpp sqlite_util.cpp content_files.cpp file_ops.cpp
  sha256.cpp)
target_link_libraries(fm_storage PUBLIC fm_algo_core PRIVATE SQLite::SQLite3 fm_warnings)
