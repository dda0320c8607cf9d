// Which files of a dataset folder are shards: complete *.h5 files only. A writer's
// temporary (`*.h5.tmp-<pid>`) never matches, so readers never see a shard in progress.
#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cstring>

#include "dataset/shard.hpp"

namespace raygate::dataset {
namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

bool is_temporary(const std::string& name) {
  const size_t at = name.rfind(".h5.tmp-");
  if (at == std::string::npos || at + 8 == name.size()) return false;
  return std::all_of(name.begin() + at + 8, name.end(), [](unsigned char c) { return std::isdigit(c); });
}

std::string join(const std::string& dir, const std::string& name) {
  return ends_with(dir, "/") ? dir + name : dir + "/" + name;
}

// Regular files of dir whose name passes `keep`, in name order.
template <typename Keep>
std::vector<std::string> files_of(const std::string& dir, Keep keep) {
  DIR* d = ::opendir(dir.c_str());
  if (!d) throw DatasetError(dir + ": cannot list the folder: " + std::strerror(errno));
  std::vector<std::string> names;
  while (const dirent* entry = ::readdir(d)) {
    const std::string name = entry->d_name;
    if (name.empty() || name[0] == '.' || !keep(name)) continue;
    struct stat st;
    if (::stat(join(dir, name).c_str(), &st) == 0 && S_ISREG(st.st_mode)) names.push_back(name);
  }
  ::closedir(d);
  std::sort(names.begin(), names.end());
  std::vector<std::string> paths;
  for (const auto& n : names) paths.push_back(join(dir, n));
  return paths;
}

}  // namespace

std::vector<std::string> list_shards(const std::string& dir_or_file) {
  struct stat st;
  if (::stat(dir_or_file.c_str(), &st) != 0) throw DatasetError(dir_or_file + ": no such file or folder");
  if (!S_ISDIR(st.st_mode)) return {dir_or_file};
  auto shards = files_of(dir_or_file, [](const std::string& n) { return ends_with(n, ".h5"); });
  if (shards.empty()) throw DatasetError(dir_or_file + ": no shards (*.h5) in this folder");
  return shards;
}

std::vector<std::string> list_temporaries(const std::string& dir) {
  struct stat st;
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return {};
  return files_of(dir, is_temporary);
}

}  // namespace raygate::dataset
