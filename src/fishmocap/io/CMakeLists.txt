fishmocap_module(NAME io
  SOURCES results_csv.cc box_plot.cc
  PUBLIC_DEPS fishmocap_model
  TESTS results_csv_test.cc box_plot_test.cc)
