# ctest helper: the firmware objects (controller + compiled-in policy) must not
# reference the heap, exceptions, thread-safe statics or atexit.
#   cmake -DNM=nm "-DOBJECTS=a.o;b.o" -P check_symbols.cmake
if(NOT NM OR NOT OBJECTS)
  message(FATAL_ERROR "check_symbols.cmake: give -DNM=... and -DOBJECTS=...")
endif()
set(bad "")
foreach(obj ${OBJECTS})
  execute_process(COMMAND "${NM}" -C --undefined-only "${obj}" RESULT_VARIABLE rc OUTPUT_VARIABLE syms)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${NM} failed on ${obj}")
  endif()
  message("${obj}: undefined symbols:\n${syms}")
  # A sanitizer build's hooks (__asan_stack_malloc_0, ...) are the instrumentation's, not the firmware's.
  string(REGEX REPLACE "[^\n]*__(asan|ubsan)_[^\n]*" "" syms "${syms}")
  string(REGEX MATCHALL "[^\n]*(malloc|calloc|realloc|free|operator new|operator delete|__cxa_throw|__cxa_allocate_exception|__cxa_guard|__cxa_atexit|__gxx_personality|_Unwind)[^\n]*" hits "${syms}")
  if(hits)
    list(APPEND bad ${hits})
  endif()
endforeach()
if(bad)
  message(FATAL_ERROR "the firmware references forbidden symbols:\n${bad}")
endif()
message("firmware objects: no heap, no exceptions, no guards, no atexit")
