// Built-in fish species, generated procedurally from one table of shape data.
//
// Every species model is in the body frame of fish_model.h (metres; origin at
// the root joint "head", +x forward, +y left, +z up) and has:
//   - mesh groups "body", "caudal_fin", "dorsal_fin", "anal_fin" and
//     "pectoral_fins" (left and right); each group is a closed, consistently
//     wound (outward normals), 2-manifold triangle mesh. Fins are thin closed
//     shells whose two sides meet at the fin's rim, so the rim is a silhouette
//     edge for the edge-buffer method (reference 4.1);
//   - the joint chain head → spine_1 … spine_4 → caudal_1 … caudal_3, with
//     parallel axes (identity rest rotations) along −x;
//   - smooth skin weights: each vertex blends the two chain joints around its
//     position along the length (smoothstep in between).
// Roughly 1000–1200 vertices each.
#pragma once

#include <string>
#include <vector>

#include "fishmocap/model/fish_model.h"

namespace fishmocap {

// Description of one built-in species.
struct SpeciesInfo {
  std::string name;             // e.g. "sailfin_molly_female"
  std::string scientific_name;  // e.g. "Poecilia latipinna"
  std::string description;      // one line: sex, features
  double length = 0.0;          // total length, snout to caudal fin tip, metres
};

// All built-in species, in table order.
std::vector<SpeciesInfo> BuiltInSpecies();

// True when name is a built-in species.
bool IsBuiltInSpecies(const std::string& name);

// Generates the model of a built-in species. Throws fishmocap::Error for an
// unknown name; the message lists the known ones.
FishModel MakeSpeciesModel(const std::string& name);

}  // namespace fishmocap
