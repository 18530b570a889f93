// The results file's layout as one table: every dataset with its shape, type, maker and MPI split.
//
// File layout (one file per run; M members, N = N_max grains, S samples, K snapshot times, B blobs):
//
//   /                       root attributes, all scalar:
//     chainsim_version, git_revision, kokkos_version, backend, scene (the scene file's text)
//                           variable-length UTF-8 strings
//     complete              int32, 1 for a finished run, 0 for a checkpoint of an unfinished one
//     wall_seconds          double
//     grain_steps           double
//   /members/{v_i,p,eta,dt,gravity,mass,diameter}   double [M]
//   /members/grains                                 int64  [M]
//   /members/{method,precision,law}                 variable-length UTF-8 strings [M]
//   /peaks/{value,time}                             double [M][N]     only if has_peaks
//   /pulse/{max_compression,displacement}           double [M][N]     only if has_pulse
//       (max_compression, pulse_displacement)
//   /energy/{time,total,drift}                      double [M][S]     only if has_energy
//   /front/{time,grain,window}                      double [M][S]     only if has_front
//       (front_time, front_grain, window_grains)
//   /snapshots/requested                            double [K]        only if K > 0
//   /snapshots/time                                 double [M][K]
//   /snapshots/{velocity,displacement}              double [M][K][N]
//   /snapshots/acceleration                         double [M][K][N]  only if snapshot_acceleration
//   /series/grains                                  int64  [G]        only if has_series (G chosen grains)
//   /series/time                                    double [M][T]     (T stops: the samples, every_steps)
//   /series/{displacement,velocity,acceleration,kinetic_energy,potential_energy}  double [M][T][G]
//   /grains/{mass,radius}                           double [M][N]     only if has_grains
//   /striker/{mass,speed}                           double [M]        only if has_striker
//   /striker/{time,velocity,displacement}           double [M][S]
//   /model/summary                                  variable-length UTF-8 strings [M], only if has_model
//   /status/code                                    int32  [M]        (Status)
//   /status/step                                    int64  [M]
//   /status/time                                    double [M]
//   /status/message                                 variable-length UTF-8 strings [M]
//   /checkpoint                                     only in files of unfinished runs:
//     samples_done (attribute), energy0 [M], stopped [M], blob_names [B], blobs/0..B-1 (uint8)
//     checksums of what a resume takes, as attributes: blob_crc32 (uint32 [B], zlib's crc32 of
//     each blob), checksummed (fixed-length strings: the items) and checksums (uint64, one each)
//
// NaN marks "no value". 2-D and 3-D datasets are chunked by member (one row, or one member's K x N
// block; small rows are grouped to about 64 KiB, large ones capped at 1 MiB) and compressed with
// shuffle + deflate 4. A dataset with a zero-size dimension is stored contiguous and empty. On
// read, the has_* flags are set from which groups exist; nothing else is optional.
//
// The table below is that layout; the writer, the reader, the validation, the checkpoint digest,
// the collective (MPI) writer, the MPI split of a resumed run and `chainsim info` all walk it.
// Datasets are created in table order. Adding a dataset: one entry here, its RunResults field,
// the kernel that fills it (and, for a new observer group, its Presence in results_schema.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "ensemble/results.hpp"

namespace chainsim::schema {

// The extents of a dataset. N and S are each bound by the first dataset of a group that has
// them (every table of a group has the same columns; writing also requires every N of the file
// to be the same, N_max); M, K, B, and the series' G (chosen grains) and T (stops) are the file's.
enum class Shape { M, MxN, MxS, MxK, MxKxN, K, B, Blobs, G, MxT, MxTxG };  // Blobs: B datasets of bytes, any length
enum class Element { F64, I64, I32, String, Bytes };
// How MPI ranks share a dataset: each writes its members' rows; rank 0 writes it; each writes its
// own checkpoint blobs (in rank order).
enum class Split { Rows, Lead, RankBlobs };

// The RunResults field a dataset lives in. Tables are M x (N, S or K); [M][K][N] is a flat vector.
using Field = std::variant<std::vector<double>*, std::vector<std::int64_t>*, std::vector<int>*,
                           std::vector<std::string>*, Table*, std::vector<std::vector<unsigned char>>*>;

// The first byte of a field's values (strings and blobs: the vector of them).
inline const void* data_of(const Field& f) {
  return std::visit(
      [](auto* p) -> const void* {
        if constexpr (std::is_same_v<decltype(p), Table*>)
          return p->data.data();
        else
          return p->data();
      },
      f);
}

// Which observer or option makes a group: present() says whether r has it (null: always, and a
// file without it is not a chainsim file); mark() sets that on read, when the group exists.
struct Presence {
  const char* made_by;
  bool (*present)(const RunResults& r);
  void (*mark)(RunResults& r);
  bool observer;  // listed among the observers by `chainsim info`
  // Added in 0.2.0 (the chain models): a checkpoint of 0.1 names none of its items, so the
  // checkpoint digest leaves the group out where it is absent, and those files still verify.
  bool since_0_2 = false;
};

struct Dataset {
  const char* path;  // "/peaks/value"
  Shape shape;
  Element element;
  const Presence* presence;
  Split split;
  const char* field;  // the RunResults member, as in messages: "peak_value"
  Field (*get)(RunResults& r);

  std::string group() const;  // "/peaks"
  std::string name() const;   // "value"
  bool present(const RunResults& r) const { return !presence->present || presence->present(r); }
  bool per_member() const { return split == Split::Rows; }
  int rank() const;  // number of dimensions (Blobs: 1, each)
  // The field; the const overload hands out the same pointers for reading only.
  Field of(RunResults& r) const { return get(r); }
  Field of(const RunResults& r) const { return get(const_cast<RunResults&>(r)); }  // NOLINT: read only
};

// Every dataset of the file, in creation order.
const std::vector<Dataset>& datasets();
// The presences of the datasets, each once, in table order.
std::vector<const Presence*> presences();

// Scalar attributes: the root's, and /checkpoint's samples_done. Written before the datasets of
// their group. (The checkpoint's checksum attributes are computed: checkpoint_digest.hpp.)
using AttributeField = std::variant<std::string*, double*, bool*, std::int64_t*>;
struct Attribute {
  const char* group;  // "/" or "/checkpoint"
  const char* name;
  Element element;    // bool fields are stored as I32 (0 or 1)
  const char* field;
  AttributeField (*get)(RunResults& r);
  AttributeField of(RunResults& r) const { return get(r); }
  AttributeField of(const RunResults& r) const { return get(const_cast<RunResults&>(r)); }  // NOLINT: read only
};
const std::vector<Attribute>& attributes();

// What a dataset or attribute means, for `chainsim schema` and the Python package that labels the
// file from it. Metadata only: nothing of it is written to the file.
struct Meaning {
  const char* path;      // a dataset's path, or "GROUP@NAME" for an attribute ("/@complete")
  const char* variable;  // its name in Python's xarray.Dataset
  const char* role;      // "parameter": a coordinate of the member dimension; "coordinate": of its
                         // group's datasets; "index": its dimension's coordinate; "data"
  const char* units;     // "1": a number without units; "": not a quantity (strings, codes, bytes)
  const char* description;
  const char* inner = nullptr;  // the N dimension's name where it counts contacts, not grains
};
// Throws std::logic_error for an entry the meanings table lacks.
const Meaning& meaning(const Dataset& d);
const Meaning& meaning(const Attribute& a);
// The names of d's dimensions, outermost first: member (M), grain or contact (N), sample (S),
// snapshot (K), blob (B), series_grain (G), series_stop (T).
std::vector<std::string> dimension_names(const Dataset& d);
struct Dimension {
  const char* name;
  char letter;        // the extent it has: 'M', 'N', 'S', 'K', 'B', 'G' or 'T'
  int numbered_from;  // the number of its first element (grain 1 on top), or -1: not numbered
  const char* description;
};
const std::vector<Dimension>& dimensions();
const char* shape_name(Shape s);      // "MxN"
const char* element_name(Element e);  // "float64", "int64", "int32", "string", "bytes"
const char* split_name(Split s);      // "rows", "lead", "rank_blobs"

// The groups that hold the datasets, in creation order ("/members", ..., "/checkpoint"; the
// Blobs dataset is a group of its own inside its group).
std::vector<std::string> groups();

// The extents of r's datasets: M, K, B, and N and S per group; found from the fields (N of an
// [M][K][N] dataset from its size; with no members, max_grains()).
struct Extents {
  std::size_t m = 0, k = 0, b = 0, g = 0, t = 0;
  // The extent of `letter` ('N' or 'S') in `group`, bound by its first dataset that has it.
  std::size_t inner(const std::string& group, char letter) const;
  std::vector<std::pair<std::string, std::size_t>> n, s;  // group, extent
};
Extents extents_of(const RunResults& r);

// The dimensions of d from the extents (a writer's are the file's).
std::vector<std::size_t> dims(const Dataset& d, const Extents& e);

// The number of elements of one member's row of a per-member dataset.
std::size_t row_elements(const Dataset& d, const Extents& e);
// The bytes of one element in memory (native); 0 for strings.
std::size_t element_size(Element e);

// Whether `shape` has the extent `letter` ('M', 'N', 'S', 'K', 'G', 'T').
bool has_extent(Shape shape, char letter);

// Throws h5::Failure("inconsistent results: ...") unless every present dataset's field has the
// size its shape says (what HDF5 will read from the vectors: a mismatch would read past them).
void validate(const RunResults& r);

}  // namespace chainsim::schema
