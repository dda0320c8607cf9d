#pragma once
// Every file raygate writes is replaced atomically: written to a temporary sibling, fsynced,
// renamed over the final name, and the folder fsynced. A reader sees the old file or the new
// one, never half of one; a failure leaves the old file as it was and removes the temporary;
// a crash leaves at most a `<name>.tmp-<pid>` sibling.
#include <functional>
#include <string>

namespace raygate {

// "<path>.tmp-<pid>": in the same folder, so the rename stays within one file system; the pid
// tells a dead writer's leftover from a live one's.
std::string temporary_path(const std::string& path);

// Replaces `path` by what `write` writes into the temporary it is given (temporary_path(path)
// plus `suffix`, for writers that choose the format by the name's ending, e.g. ".mp4"). When
// `write` throws, its exception is passed on; any other failure throws one std::runtime_error
// line naming `path`. Either way the temporary is gone and `path` is as it was.
void replace_file(const std::string& path, const std::function<void(const std::string& temporary)>& write,
                  const std::string& suffix = "");

// replace_file with `content` as the whole file.
void write_file_atomically(const std::string& path, const std::string& content);

// replace_file with a copy of the file `from`.
void copy_file_atomically(const std::string& from, const std::string& to);

// The end of replace_file, for writers that fill their temporary over several calls (a
// video): fsyncs `temporary`, moves it over `path`, fsyncs the folder; on failure removes
// `temporary` and throws naming `path`.
void commit_file(const std::string& temporary, const std::string& path);

// The step after the fsync: renames `from` to `to` and fsyncs the folder. With
// `overwrite` false an existing `to` is never replaced (shards): std::errc::file_exists.
// Throws std::system_error naming `to`, with errno's code; `from` is left in place.
void move_into_place(const std::string& from, const std::string& to, bool overwrite = true);

// fsync of a file's data; throws std::system_error naming `path`.
void fsync_file(const std::string& path);

// fsync of a folder, so that a rename in it is durable. Best effort: some file systems
// refuse fsync on folders, and the rename it follows has already happened.
void sync_folder(const std::string& folder);

}  // namespace raygate
