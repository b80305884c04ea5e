fishmocap_module(NAME camera LAYER 2
  SOURCES pinhole_camera.cc refractive_camera.cc refractive_batch.cc
  PUBLIC_DEPS fishmocap_geometry
  TESTS pinhole_camera_test.cc refractive_camera_test.cc
  TEST_DEPS Ceres::ceres ${OpenCV_LIBS})
# The batch kernels vectorise only when square roots set no errno and floating
# point may be evaluated speculatively (refractive_batch.cc).
# The shared precompiled header was built without these options, so GCC would
# refuse it here (-Winvalid-pch).
set_source_files_properties(refractive_batch.cc PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math"
                            SKIP_PRECOMPILE_HEADERS ON)
if(FISHMOCAP_BUILD_TESTS)
  # The batch kernels' baseline build, which CPUs with AVX2 would not run.
  add_test(NAME RefractiveCamera.BatchProjectionBaselineInstructionSet
           COMMAND refractive_camera_test --gtest_filter=RefractiveCamera.BatchProjectionAgreesWithProjectPointByPoint)
  set_tests_properties(RefractiveCamera.BatchProjectionBaselineInstructionSet PROPERTIES ENVIRONMENT FISHMOCAP_SIMD=baseline)
  # The Fermat reference of the refraction tests: points per camera kind.
  if(FISHMOCAP_SANITIZE)
    target_compile_definitions(refractive_camera_test PRIVATE FISHMOCAP_FERMAT_POINTS=3000)
  else()
    target_compile_definitions(refractive_camera_test PRIVATE FISHMOCAP_FERMAT_POINTS=100000)
  endif()
endif()
