// Reading stage: a row source read ahead on a thread of its own (two sensors' files parsed at once).
#pragma once

#include <cstddef>
#include <memory>

#include "kneeimu/recording.hpp"

namespace kneeimu {

/// Rows read ahead by read_ahead's thread at a time (a block); it holds at most 4 blocks.
inline constexpr std::size_t kReadAheadRows = 4096;

/// `rows` read ahead on a thread of its own, in blocks of kReadAheadRows rows (bounded memory: the
/// same 4 blocks reused), so that two sensors' files are parsed at once. The rows, and an error
/// with every row before it, come out exactly as `rows` gives them: an error surfaces at the row
/// where the file has it, never earlier, whichever thread met it first. source(), device_id() and
/// rate_hz() are those of `rows`, taken before its thread starts.
std::unique_ptr<ImuRowSource> read_ahead(std::unique_ptr<ImuRowSource> rows);

}  // namespace kneeimu
