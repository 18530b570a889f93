// What a name in the file system is, and whether chainsim may read it: for every layer that opens
// a file (the scene's text files in model/, the results file in io/).
#pragma once

#include <sys/stat.h>

#include <string>

namespace chainsim {

// What a name is, by lstat: a link is a link, never what it points to.
enum class NameKind { Absent, Regular, Directory, Link, Other };
NameKind name_kind(const std::string& path, struct stat* st = nullptr);

// Why a file of this kind is not a regular file ("is a directory", "is a FIFO, not a regular
// file"), or "" for a regular file.
std::string kind_refusal(const struct stat& st);

// Why chainsim may not read `path` as a file ("is a FIFO ...", "is a directory"), or "" when it
// may: checked on the opened file (non-blocking, so a FIFO or a device cannot hang the open).
// Links to regular files are read as those files.
std::string read_refusal(const std::string& path);

}  // namespace chainsim
