# server/CMakeLists.txt is filled in with the lodglobe executable below.
