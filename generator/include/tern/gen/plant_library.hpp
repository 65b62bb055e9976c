// A plant library: a shared object that registers a user's plants with an installed
// tern (`tern --plants lib.so ...`). tern_add_plant() (cmake/TernPlant.cmake) builds
// one from a plant header; by hand it is one source file:
//
//   #include "cartpole.hpp"
//   #include "tern/gen/plant_library.hpp"
//   TERN_PLANT_LIBRARY(plants.push_back(tern::gen::describe<CartPole>("CartPole", "cartpole.hpp"));)
//
// The library and tern exchange C++ objects (PlantInfo, the Plant interface), so they
// must be built by the same compiler against the same tern: the ABI string below is
// compared when the library is loaded, and a mismatch is refused with a message.
// Everything a library needs from tern is in headers (plant_model.hpp): it links to
// nothing of tern's.
#pragma once

#include <string>
#include <vector>

#include "tern/gen/plant_model.hpp"

namespace tern::gen {

inline std::string plant_library_abi() {
  return std::string("tern-plants/2 (" __VERSION__ ") ") + std::to_string(sizeof(PlantInfo)) + "/" +
         std::to_string(sizeof(ParamInfo)) + "/" +
         std::to_string(sizeof(PlantVariant)) + "/" + std::to_string(sizeof(ProblemSpec)) + "/" +
         std::to_string(sizeof(AxisSpec));
}
inline const std::string kPlantLibraryAbi = plant_library_abi();

}  // namespace tern::gen

// The library's two entry points; the body fills std::vector<PlantInfo>& plants.
#define TERN_PLANT_LIBRARY(...)                                                                   \
  extern "C" __attribute__((visibility("default"))) const char* tern_plant_library_abi() {      \
    static const std::string abi = ::tern::gen::plant_library_abi();                            \
    return abi.c_str();                                                                         \
  }                                                                                             \
  extern "C" __attribute__((visibility("default"))) void tern_plant_library_plants(             \
      std::vector<::tern::gen::PlantInfo>* tern_plants_out) {                                   \
    std::vector<::tern::gen::PlantInfo>& plants = *tern_plants_out;                             \
    __VA_ARGS__                                                                                 \
  }
