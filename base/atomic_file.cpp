#include "base/atomic_file.hpp"

#include <fcntl.h>
#include <stdio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace raygate {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail_errno(const std::string& what) { throw std::system_error(errno, std::generic_category(), what); }

// ": <errno's text>" when the failed stream call set errno; streams do not promise to.
std::string errno_reason() { return errno ? std::string(": ") + std::strerror(errno) : ""; }

std::string folder_of(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? "." : parent.string();
}

// rename that never replaces an existing file: renameat2(RENAME_NOREPLACE), or where the
// file system lacks it, link + unlink (link fails on an existing name too).
int rename_no_replace(const std::string& from, const std::string& to) {
#ifdef RENAME_NOREPLACE
  if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return 0;
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) return -1;
#endif
  if (::link(from.c_str(), to.c_str()) != 0) return -1;
  ::unlink(from.c_str());
  return 0;
}

}  // namespace

std::string temporary_path(const std::string& path) { return path + ".tmp-" + std::to_string(::getpid()); }

void fsync_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail_errno("cannot open " + path + " to fsync it");
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  errno = err;
  if (rc != 0) fail_errno("cannot fsync " + path);
}

void sync_folder(const std::string& folder) {
  const int fd = ::open(folder.empty() ? "." : folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

void move_into_place(const std::string& from, const std::string& to, bool overwrite) {
  if ((overwrite ? ::rename(from.c_str(), to.c_str()) : rename_no_replace(from, to)) != 0)
    fail_errno("cannot move " + from + " to " + to);
  sync_folder(folder_of(to));
}

void commit_file(const std::string& temporary, const std::string& path) {
  try {
    fsync_file(temporary);
    move_into_place(temporary, path);
  } catch (const std::system_error& e) {
    std::error_code ec;
    fs::remove(temporary, ec);
    throw std::runtime_error("cannot write " + path + ": " + e.code().message());
  }
}

void replace_file(const std::string& path, const std::function<void(const std::string&)>& write,
                  const std::string& suffix) {
  const std::string temporary = temporary_path(path) + suffix;
  try {
    write(temporary);
  } catch (...) {
    std::error_code ec;
    fs::remove(temporary, ec);
    throw;
  }
  commit_file(temporary, path);
}

void write_file_atomically(const std::string& path, const std::string& content) {
  replace_file(path, [&](const std::string& temporary) {
    errno = 0;
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + path + errno_reason());
    out.write(content.data(), std::streamsize(content.size()));
    out.close();  // the close is where a full disk shows for buffered data
    if (!out) throw std::runtime_error("cannot write " + path + errno_reason());
  });
}

void copy_file_atomically(const std::string& from, const std::string& to) {
  replace_file(to, [&](const std::string& temporary) {
    std::error_code ec;
    fs::copy_file(from, temporary, fs::copy_options::overwrite_existing, ec);
    if (ec) throw std::runtime_error("cannot write " + to + ": " + ec.message());
  });
}

}  // namespace raygate
