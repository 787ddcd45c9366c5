# storage/files: file formats (PLY meshes, landmark JSON). SQLite storage comes with the daemon.
add_library(fm_storage_files files/ply.cpp files/landmarks_json.cpp files/atomic_write.cpp)
target_link_libraries(fm_storage_files PUBLIC fm_algo_mesh PRIVATE nlohmann_json::nlohmann_json fm_warnings)
