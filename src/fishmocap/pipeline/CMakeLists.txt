fishmocap_module(NAME pipeline LAYER 9
  SOURCES project_points.cc demo.cc synth_dataset.cc evaluate.cc silhouette_agreement.cc render_contour.cc track_run.cc track_settings.cc view_input.cc intrinsics_calibration.cc tank_calibration.cc calibration_refinement.cc calibration_from_points.cc synth_calibration.cc report.cc batch.cc
  PUBLIC_DEPS fishmocap_scene fishmocap_fit fishmocap_imaging fishmocap_track fishmocap_io
  PRIVATE_DEPS fishmocap_synth fishmocap_imaging fishmocap_model fishmocap_silhouette nlohmann_json::nlohmann_json TBB::tbb
  TESTS calibration_from_points_test.cc project_points_test.cc synth_dataset_test.cc evaluate_test.cc silhouette_agreement_test.cc parsers_fuzz_test.cc intrinsics_calibration_test.cc tank_calibration_test.cc calibration_refinement_test.cc view_input_test.cc track_run_test.cc report_test.cc batch_test.cc
  TEST_DEPS fishmocap_io fishmocap_imaging fishmocap_synth fishmocap_fit_test_support)
