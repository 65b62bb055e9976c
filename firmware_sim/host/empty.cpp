// Placeholder so the library has a source before the simulator lands.
