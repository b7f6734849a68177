#lfslam_refocus : synthetic - aperture refocusing(the focal - plane baseline for now).
add_library(lfslam_refocus focal_plane_refocus.cpp)
    target_link_libraries(lfslam_refocus PUBLIC lfslam_core)
