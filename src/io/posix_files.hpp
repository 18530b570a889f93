// Files by POSIX calls: write bytes and flush them to the disk, rename into place, sync. No call
// here follows a symbolic link or writes through a hard link for a name it creates, replaces or
// removes: a link where a file of chainsim's should be is refused, never written through.
#pragma once

#include <string>
#include <vector>

#include "common/file_kinds.hpp"  // name_kind, read_refusal

namespace chainsim {

// Why chainsim may not rename a file onto `path` ("is a symbolic link: ..."), or "" when it may:
// the name is absent or a regular file (a hard-linked one too: its other names keep the old file).
std::string replace_refusal(const std::string& path);

// `bytes` at `path` (created or truncated), flushed to the disk; on failure nothing of this call's
// is left there and FileError "PATH: reason" is thrown. A link, FIFO, device or directory at
// `path` is refused (FileError), untouched.
void write_whole(const std::string& path, const std::vector<unsigned char>& bytes);

// An empty regular file at `path`, created anew (a stale regular file of the name, hard-linked
// or not, is unlinked first; a link or anything else there is a FileError "PATH: reason").
void create_fresh(const std::string& path);

// Renames `staging` to `path` and flushes the directory; on failure (or a link, FIFO, device or
// directory at `path`) removes `staging` and throws FileError "PATH: reason".
void move_into_place(const std::string& staging, const std::string& path);

// The data of `path` reaches the disk (before a rename makes it the file). A file system that
// cannot fsync (EINVAL, EROFS) is not an error; an I/O error or a full disk is (h5::Failure).
void sync_to_disk(const std::string& path);

// The directory entry of a rename reaches the disk too: after a power cut the new name is there.
// Best effort: the file itself is already whole on the disk.
void sync_directory_of(const std::string& path);

}  // namespace chainsim
