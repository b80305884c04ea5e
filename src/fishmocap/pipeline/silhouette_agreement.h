// `fishmocap evaluate --silhouettes`: how well a result's fitted model covers
// the fish in a synthetic dataset's masks (issue: the individual's shape).
#pragma once

#include <filesystem>
#include <vector>

#include "fishmocap/model/fish_model.h"

namespace fishmocap {

// Per (frame, camera) of up to max_frames frames spread evenly over the
// result's frames with a trusted pose: the intersection over union of the
// dataset's mask (masks/<camera>/%06d.png, all fish) with the ray-traced
// masks of every trusted row of that frame (`model` at the row's parameters,
// the rig of the rows' bend count; a fish with its own model in `result`,
// track --estimate-shape's fish_<id>.glb, that model). 1 is a perfect
// cover. Throws fishmocap::Error naming a missing or unreadable file.
struct SilhouetteAgreement {
  std::vector<double> iou;  // one per (frame, camera) with some fish in the mask or the model
  int frames = 0;
};
SilhouetteAgreement MeasureSilhouetteAgreement(const std::filesystem::path& dataset,
                                               const std::filesystem::path& result, const FishModel& model,
                                               int max_frames = 40);

}  // namespace fishmocap
