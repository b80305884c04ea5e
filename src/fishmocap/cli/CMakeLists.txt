add_executable(fishmocap main.cc scene_commands.cc demo_command.cc)
target_link_libraries(fishmocap PRIVATE fishmocap_pipeline CLI11::CLI11)
