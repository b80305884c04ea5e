fishmocap_module(NAME camera
  SOURCES pinhole_camera.cc refractive_camera.cc
  PUBLIC_DEPS fishmocap_geometry
  TESTS pinhole_camera_test.cc refractive_camera_test.cc
  TEST_DEPS Ceres::ceres ${OpenCV_LIBS})
if(FISHMOCAP_BUILD_TESTS)
  # The Fermat reference of the refraction tests: points per camera kind.
  if(FISHMOCAP_SANITIZE)
    target_compile_definitions(refractive_camera_test PRIVATE FISHMOCAP_FERMAT_POINTS=3000)
  else()
    target_compile_definitions(refractive_camera_test PRIVATE FISHMOCAP_FERMAT_POINTS=100000)
  endif()
endif()
