// The machine's memory bandwidth, STREAM-style, for the solver table: a sweep's
// streamed bytes per second next to what this machine's memory can move.
#pragma once

#include <cstddef>

namespace tern::bench {

// The STREAM triad a[i] = b[i] + s * c[i] over float arrays of `bytes_per_array`
// each (well beyond the caches), with `threads` OpenMP threads (0: all cores); the
// best of `repetitions`, counting 3 arrays x 4 bytes per element (STREAM's
// convention: the write-allocate reads are not counted). Bytes per second.
double stream_triad_bytes_per_second(int threads, size_t bytes_per_array = size_t{256} << 20, int repetitions = 5);

}  // namespace tern::bench
