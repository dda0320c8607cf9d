#include "dataset/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <fstream>
#include <stdexcept>
#include <system_error>

namespace raygate::dataset {
namespace fs = std::filesystem;

namespace {

void fsync_path(const fs::path& p, int flags) {
  const int fd = ::open(p.c_str(), flags);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

fs::path temporary_for(const fs::path& path) {
  fs::path tmp = path;
  tmp += ".tmp-" + std::to_string(getpid());
  return tmp;
}

// Renames the finished temporary over `path`, then makes the rename durable.
void commit(const fs::path& tmp, const fs::path& path) {
  fsync_path(tmp, O_RDONLY);
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot write " + path.string() + ": " + ec.message());
  }
  sync_folder(path.parent_path());
}

}  // namespace

void sync_folder(const fs::path& folder) { fsync_path(folder.empty() ? fs::path(".") : folder, O_RDONLY | O_DIRECTORY); }

void write_file_atomically(const fs::path& path, const std::string& content) {
  const fs::path tmp = temporary_for(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << content;
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error("cannot write " + path.string());
    }
  }
  commit(tmp, path);
}

void copy_file_atomically(const fs::path& from, const fs::path& to) {
  const fs::path tmp = temporary_for(to);
  std::error_code ec;
  fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot write " + to.string() + ": " + ec.message());
  }
  commit(tmp, to);
}

}  // namespace raygate::dataset
