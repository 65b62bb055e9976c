// A plant library built "for another tern": its ABI string is not this tern's. The
// entry point would register a valid plant; tern must refuse the file before calling it.
#include "tern/gen/plant_library.hpp"
#include "tern/plants/dynamics.hpp"

extern "C" __attribute__((visibility("default"))) const char* tern_plant_library_abi() {
  return "tern-plants/0 (another compiler) 1/2/3/4";
}
extern "C" __attribute__((visibility("default"))) void tern_plant_library_plants(
    std::vector<tern::gen::PlantInfo>* plants) {
  plants->push_back(tern::gen::describe<tern::plants::Integrator1>("tern::plants::Integrator1", "dynamics.hpp"));
  plants->back().name = "wrong-abi";
}
