#pragma once
// Small text files (run state, curves, tables) replaced atomically: a reader sees the old
// file or the new one, never half of one, and a crash leaves at most a `.tmp-<pid>` sibling.
#include <filesystem>
#include <string>

namespace raygate::dataset {

// Writes `content` to a temporary sibling, fsyncs it, renames it over `path`, fsyncs the
// folder. Throws std::runtime_error naming `path`; the temporary is removed on failure.
void write_file_atomically(const std::filesystem::path& path, const std::string& content);

// The same for a copy of the file `from`.
void copy_file_atomically(const std::filesystem::path& from, const std::filesystem::path& to);

// fsync of a folder, so that a rename in it is durable.
void sync_folder(const std::filesystem::path& folder);

}  // namespace raygate::dataset
