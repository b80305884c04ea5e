// Which blob of which view is which fish, and which blobs are mirror images
// (reference section 3.2, "silhouette mapping").
//
// A fish near a wall appears again, mirrored, in the glass; seen from below,
// the water surface mirrors it by total internal reflection. A mirror image is
// seen along a ray that, continued straight, would leave the water, and it is
// farther along its light path than the fish itself, so it mostly looks
// smaller (not always: a wall can show broadside a fish the camera sees
// end-on).
//
// - Several views: blobs of different views belong to one fish when their
//   refracted centroid rays pass within `ray_tolerance` of one point inside
//   the water volume (grown by `water_margin`); a blob cut by the image
//   border adds a fish length to the tolerance. The best such groups (most
//   views; then those whose rays meet inside the water itself, not only in
//   the margin; then the largest blobs, their total area weighted by
//   1 / (1 + (spread / (0.1 fish lengths))²); then the smallest spread) are
//   taken greedily, up to max_fish. A mirror image can be larger than the
//   fish (a fish close to a wall, seen from above), but its ray, continued
//   straight, meets the other views' rays beyond the mirroring face, or, with
//   the fish's blob of another view, misses them by about twice the fish's
//   distance from that face. A group after the first whose blobs are all
//   mirror images of kept blobs (below) and whose rays meet outside the
//   water is the mirror images of a fish at a wall, seen in several views:
//   no fish.
// - A blob in a view that no group explains is kept as a single-view fish (up
//   to max_fish in all) unless it is a mirror image of a kept blob of its
//   view: most of its bounding box lies where the other blob appears when the
//   points on its contour rays inside the water, at some common distance
//   along them, are mirrored in the water surface or in a wall's outer face
//   (that box grown by `mirror_tolerance` blob sizes), and it is not larger
//   than that blob (whatever its size when that blob belongs to a fish seen
//   in several views). Nor is it kept when another view, searched in the whole
//   image, would see the water part of its centroid ray entirely and has no
//   blob near any point of it (a flicker on a static edge seen by one camera
//   is no fish the other cannot see).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fishmocap/camera/refractive_camera.h"
#include "fishmocap/geometry/ray.h"
#include "fishmocap/imaging/observed_contour.h"
#include "fishmocap/scene/scene.h"

namespace fishmocap {

struct BlobView {
  const RefractiveCamera* camera = nullptr;
  const std::vector<ObservedBlob>* blobs = nullptr;  // this frame's blobs of the view
  // The blobs were searched for in the whole image, so a fish the camera
  // sees would be among them.
  bool whole_image = false;
  // Pixels where a track predicts one of its fish in this view (its root,
  // projected): a blob whose bounding box holds one is explained by a track
  // as a fish, and is never taken for a mirror image.
  std::vector<Eigen::Vector2d> tracked_pixels = {};
};

struct AssociationOptions {
  // Metres. Centroid rays of different views hit different points of the body,
  // so the tolerances scale with the fish's length.
  double fish_length = 0.05;
  double ray_tolerance_lengths = 0.5;  // ray spread allowed, in fish lengths
  double water_margin_lengths = 0.25;  // growth of the water volume, in fish lengths
  double mirror_tolerance = 0.5;       // in blob sizes (square root of the area)
  int max_fish = 1;
  void Check() const;
};

// What a blob was found to be.
enum class BlobRole { kFish, kMirrorImage, kUnexplained };
const char* BlobRoleName(BlobRole role);  // "fish", "mirror", "unexplained"

// The planes in which a camera can see the tank's content mirrored: those of
// the water surface and the outer faces of the walls and bottom that some of
// its rays in the water meet beyond the critical angle, n_water sin θ > n_air
// (θ from the face's normal; across a parallel glass pane the condition is
// the same, Snell's law keeping n sin θ), so that the face reflects totally.
// A partial (Fresnel) reflection of a few per cent does not show in a
// segmentation. The rays are those of a grid of pixels over the image. A
// camera above the water, for one, sees no mirror image in the surface it
// looks through, nor in the bottom beneath it, but may in the side walls.
// As {outward normal, offset}, world frame.
std::vector<Plane3d> MirrorFaces(const Tank& tank, const RefractiveCamera& camera);

struct AssociatedFish {
  std::vector<int> blob_of_view;        // index into the view's blobs, or -1
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // where the rays meet (metres); single view: unknown
  int num_views = 0;
};

struct BlobAssociation {
  std::vector<AssociatedFish> fish;        // at most max_fish, most views first
  std::vector<std::vector<BlobRole>> role;  // [view][blob]
  // Other pairings of the fish's blobs: groups of several views that are not
  // a kept fish's blobs (nor some of them), whose blobs are all fish blobs
  // and whose rays meet inside the water, in the order of the ranking. Fish that the views see in line (one behind
  // the other in one view, side by side in another) pair up either way.
  std::vector<AssociatedFish> alternatives;
};

// Associates one frame's blobs. Views with a null camera or no blobs take
// part with nothing. Throws fishmocap::Error for invalid options.
BlobAssociation AssociateBlobs(const std::vector<BlobView>& views, const Tank& tank,
                               const AssociationOptions& options);

// Where a fish seen in the blobs `blob_of_view` (index per view, -1: none;
// at least one) may hide in the views where it has no blob: behind another
// fish, merged into that fish's blob. For each such view, the blob of an
// associated fish (BlobRole::kFish) whose centroid ray meets the fish's
// blobs' centroid rays within options.ray_tolerance_lengths fish lengths, at
// a point inside the water grown by options.water_margin_lengths (as for
// AssociateBlobs' groups, but without its allowance for blobs cut by the
// image border), the one whose rays meet best; -1 where none.
std::vector<int> HiddenBlobs(const BlobAssociation& association, const std::vector<BlobView>& views,
                             const std::vector<int>& blob_of_view, const Tank& tank,
                             const AssociationOptions& options);

}  // namespace fishmocap
