# The compiler flags of firmware code, in one place: the toolchain file, tern's strict
# checks of the runtime and generated headers, the host-compiled firmware of the
# software-in-the-loop simulator, the Cortex-M images, and (installed with the package)
# a user's firmware project: target_compile_options(fw PRIVATE ${TERN_FIRMWARE_CXX_FLAGS}).

# What a microcontroller's C++ gives up: exceptions, RTTI, thread-safe statics, atexit
# (none of which the runtime or a generated header needs).
set(TERN_FIRMWARE_CXX_FLAGS -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit)
# The warnings firmware sources are kept clean of, as errors.
set(TERN_FIRMWARE_WARNINGS -Wall -Wextra -Wconversion -Wsign-conversion -Wshadow -Werror)
