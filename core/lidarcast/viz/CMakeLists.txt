# lidarcast_viz: PNG pictures of range images and clouds (libpng), their text (Cairo; without it,
# as in scripts/gpu/run.sh's build, the pictures have no labels).
find_package(PkgConfig)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(CAIRO IMPORTED_TARGET cairo)
endif()
lidarcast_library(lidarcast_viz ${CMAKE_CURRENT_SOURCE_DIR} lidarcast/viz
  render.cc
  rgb_image.cc
  text_overlay.cc
)
target_link_libraries(lidarcast_viz PUBLIC lidarcast_geometry PNG::PNG PRIVATE lidarcast_warnings)
if(CAIRO_FOUND)
  target_link_libraries(lidarcast_viz PRIVATE PkgConfig::CAIRO)
  target_compile_definitions(lidarcast_viz PRIVATE LIDARCAST_WITH_CAIRO=1)
else()
  message(WARNING "lidarcast: Cairo not found (libcairo2-dev): pictures without their text")
endif()
