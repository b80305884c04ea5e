// `fishmocap render`: the model contour of one pose in one camera, drawn on a
// blank or given image.
#pragma once

#include <filesystem>
#include <string>

#include "fishmocap/model/fish_rig.h"

namespace fishmocap {

// Parses "x=0.1,y=0.05,z=0.07,yaw=30,pitch=-5,roll=0,bend=10,scale=1" into a
// pose: x, y, z in metres (world frame); yaw, pitch, roll and bend values in
// degrees; bend=v applies to K = 1, bend_0=…,bend_1=… give K values; scale
// sets all three factors, scale_x/scale_y/scale_z one each. Missing keys are
// 0 (scale 1). Throws fishmocap::Error naming an unknown key or bad value.
FishPose ParsePose(const std::string& text);

struct RenderContourOptions {
  std::filesystem::path scene;
  std::string model;          // glTF file or built-in species name
  std::string model_forward = "+z", model_up = "+y";
  std::string camera;         // camera name in the scene
  std::string pose;           // ParsePose text
  std::string refraction = "exact";
  std::filesystem::path background;  // optional image to draw on (the camera's size)
  bool fill = false;          // also the ray-traced mask, tinted
};

// Draws the outer contour (green) and, with fill, the ray-traced mask (blue
// tint) and writes the PNG. Returns the number of contour samples drawn.
int RenderContour(const RenderContourOptions& options, const std::filesystem::path& output);

}  // namespace fishmocap
