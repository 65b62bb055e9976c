// A shared object that is not a plant library: no tern_plant_library_* symbols.
extern "C" __attribute__((visibility("default"))) int tern_something_else() { return 42; }
