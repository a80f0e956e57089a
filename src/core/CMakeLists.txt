add_library(hatch_core STATIC)
target_sources(hatch_core PRIVATE
    bit_grid.cpp
    edges.cpp
    hough.cpp
    pipeline.cpp
    refine.cpp
    transform.cpp
)
target_include_directories(hatch_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(hatch_core PUBLIC Eigen3::Eigen)
hatch_set_target_defaults(hatch_core)
add_library(hatch::core ALIAS hatch_core)

# Tracking across cycles and the exactly full hatch (issue 5).
target_sources(hatch_core PRIVATE tracker.cpp full_hatch.cpp)
target_sources(hatch_core PRIVATE track_window.cpp)
