// Files by POSIX calls: write bytes and flush them to the disk, rename into place, sync.
#pragma once

#include <string>
#include <vector>

namespace chainsim {

// `bytes` at `path` (created or truncated), flushed to the disk; on failure nothing of this call's
// is left there and FileError "PATH: reason" is thrown.
void write_whole(const std::string& path, const std::vector<unsigned char>& bytes);

// Renames `staging` to `path` and flushes the directory; on failure removes `staging` and throws
// FileError "PATH: cannot rename STAGING to it: reason".
void move_into_place(const std::string& staging, const std::string& path);

// The data of `path` reaches the disk (before a rename makes it the file). A file system that
// cannot fsync (EINVAL, EROFS) is not an error; an I/O error or a full disk is (h5::Failure).
void sync_to_disk(const std::string& path);

// The directory entry of a rename reaches the disk too: after a power cut the new name is there.
// Best effort: the file itself is already whole on the disk.
void sync_directory_of(const std::string& path);

}  // namespace chainsim
