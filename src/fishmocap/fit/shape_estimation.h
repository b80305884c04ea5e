// The individual's shape and size from several frames (track --estimate-shape;
// docs/model.md, "The individual's shape"): the FishShape factors and one
// uniform scale, estimated jointly with the poses of those frames.
//
// The objective is that of the frame fits summed over the frames, with each
// frame's pose at its best for the shape (variable projection: every
// evaluation re-fits the poses, warm-started), plus a prior that holds each
// shape factor at the template's, (factor − 1) / prior_sigma, and the scale
// at its start, (s − s₀) / (prior_sigma s₀), each counting as much as an
// observed point 1 px off per σ. So what the views do not show stays as the
// template has it. Levenberg–Marquardt over the factors and the scale, with
// the variable-projection Jacobian for the curvature (shape_estimation.cc:
// the shape's partial derivatives at the poses held, by central
// differences, projected off each frame's pose Jacobian, so that the fits'
// tolerance stays out of the differences) and, for the gradient, central
// differences of the cost itself at the poses held. A frame whose fit with the
// template has more than 3 times the median frame's rms (a pose the fit did
// not find) is left out, and the log says so.
//
// After it, the posterior σ of each factor is from the same information
// matrix, (JᵀJ / (σ̂² τ) + prior)⁻¹ (σ̂², τ as FitResult's); a factor is
// observable when its σ is below half the prior's: the views constrain it.
#pragma once

#include <string>
#include <vector>

#include "fishmocap/fit/fit_frame.h"
#include "fishmocap/model/fish_model.h"
#include "fishmocap/model/fish_rig.h"
#include "fishmocap/model/fish_shape.h"

namespace fishmocap {

struct ShapeEstimationOptions {
  double prior_sigma = 0.25;  // of every shape factor about 1, and of the scale relative to its start (> 0)
  // Levenberg–Marquardt iterations (>= 1); it stops sooner when a step moves
  // no factor by 0.001 or lowers the cost by less than 0.01 %.
  int max_iterations = 30;
  double step = 0.03;  // central-difference step of every factor (> 0); the scale's is step / 6 relative to it
  // Bounds of every shape factor, [1 / factor_bound, factor_bound] (> 1).
  double factor_bound = 3.0;
  // The frames' robust loss scale is at least this (pixels, > 0): a
  // template's outline is several pixels off the individual's, which a loss
  // that flattens beyond ¼ px (the segmented views' default) hardly feels.
  double min_loss_scale_px = 1.0;
  // Parameters held at their start (the shape factors in FishShape::Factors
  // order, then the scale; empty = none): what the views cannot see, such as
  // the size with one view (HeldWithOneView).
  std::vector<bool> held;
  // Throws fishmocap::Error for invalid values.
  void Check() const;
};

// One frame: its observed contours and a trusted pose (rig parameters, SI
// units) to start from.
struct ShapeFrame {
  std::vector<ViewObservation> views;
  std::vector<double> params;
};

struct ShapeEstimate {
  FishShape shape;
  double scale = 1.0;                              // the fish's uniform size factor
  std::vector<double> sigmas;                      // posterior 1σ of each shape factor, then the scale's
  std::vector<bool> observable;                    // the same order
  std::vector<std::vector<double>> params;         // each frame's pose at the estimate (left out: with the template)
  double rms_before_px = 0.0, rms_after_px = 0.0;  // over all frames' contour residuals
  std::vector<bool> used;                          // per frame: in the estimate (observed, and a fit like the others')
  int frames_used = 0;                             // how many
  int iterations = 0;
};

// The parameters one camera cannot see (ShapeEstimationOptions::held), from
// the in-water lines of sight of its frames (`line_of_sight[f]`, unit, world)
// and their poses: the scale, which the view cannot tell from the depth
// (fit_frame.h, size_uncertainty); every fin factor (a fin seen edge-on
// shows no extent); and a profile whose body axis (height: the fish's up,
// width: its left) lies on average within 60° of the line of sight
// (|cos| > 0.5: a view from above does not see the body's height).
std::vector<bool> HeldWithOneView(const FishShape& shape, const std::vector<ShapeFrame>& frames,
                                  const std::vector<Eigen::Vector3d>& line_of_sight);

// Estimates the shape of `model`'s individual from `frames` with rigs of
// `rig_options`, each frame's pose fitted with `fit` (scale held: the
// estimate's). Throws fishmocap::Error for invalid options or no frame.
ShapeEstimate EstimateShape(const FishModel& model, const RigOptions& rig_options, const FitOptions& fit,
                            const std::vector<ShapeFrame>& frames, const ShapeEstimationOptions& options = {});

}  // namespace fishmocap
