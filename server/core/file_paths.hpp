#pragma once
// The checks the sub-commands make on the paths they are given, before any work starts, so that a
// wrong path is told at once (and exit code 2) instead of after a run: a file to read must be a
// readable regular file, a file to write must be creatable (its folder exists, it is not a folder).
#include <string>

#include "server/core/result.hpp"

namespace agv {

/// Nothing, or a `bad_request` problem naming the path and why it cannot be read as a file
/// ("does not exist", "is a directory", "is not readable").
Status check_input_file(const std::string& path);

/// Nothing, or a `bad_request` problem naming the path and why no file can be written there
/// ("is a directory", "folder ... does not exist"). The file is neither created nor changed.
Status check_output_file(const std::string& path);

/// True when `path` starts with SQLite's 16-byte file header: a station database, or another
/// SQLite file (opening a store migrates it, so a file that is neither empty nor SQLite's is
/// never opened as one).
bool is_sqlite_file(const std::string& path);

}  // namespace agv
