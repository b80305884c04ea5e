fishmocap_module(NAME io
  SOURCES results_csv.cc
  PUBLIC_DEPS fishmocap_model
  TESTS results_csv_test.cc)
