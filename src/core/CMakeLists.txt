add_library(hatch_core STATIC)
target_sources(hatch_core PRIVATE
    acceptance.cpp
    bit_grid.cpp
    edges.cpp
    estimator.cpp
    full_hatch.cpp
    mount_fit.cpp
    hough.cpp
    pipeline.cpp
    rectangle.cpp
    refine.cpp
    track_window.cpp
    tracker.cpp
    transform.cpp
)
target_include_directories(hatch_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(hatch_core PUBLIC Eigen3::Eigen)
hatch_set_target_defaults(hatch_core)
add_library(hatch::core ALIAS hatch_core)
