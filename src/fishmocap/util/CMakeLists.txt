fishmocap_module(NAME util LAYER 0
  SOURCES check.cc logging.cc progress.cc assignment.cc base64.cc
  PUBLIC_DEPS spdlog::spdlog
  TESTS check_test.cc assignment_test.cc angles_test.cc)
