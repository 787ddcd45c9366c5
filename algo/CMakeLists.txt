# algo/ is pure computation: it links Eigen and nothing else (STYLE G1, G4).
add_subdirectory(core)
add_subdirectory(mesh)
add_subdirectory(features)
add_subdirectory(surface)
add_subdirectory(stats)
add_subdirectory(recon)
add_subdirectory(ssm)
add_subdirectory(pose)
