# deepbin_files: the one way files are written (atomically: temporary file, fsync, rename), the
# one binary container (magic, kind, version, payload size, checksum) of checkpoints, replay
# files and the grasp database cache, and the one way external Debian tools are found.
add_library(deepbin_files STATIC atomic_file.cpp container_file.cpp tool_paths.cpp)
target_link_libraries(deepbin_files PUBLIC deepbin_common PRIVATE fmt::fmt)
