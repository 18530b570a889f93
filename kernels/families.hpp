// The kernel families: the one table of every contact, masses and losses combination the advance
// kernel is compiled for. A family is one kernel (kernels/advance.hpp, Advance<..., F>), compiled
// in a unit of its own per precision (CMake generates those from the names below); the host puts
// each member in its family (ensemble/laws.hpp family_of) and each batch holds one family. Plain
// data (no Kokkos): host code reads it too (chainsim info). The types are in contacts.hpp.
#pragma once

namespace chainsim {

// Tags of the force laws (force_law.hpp) and of the lattice bonds (lattice_law.hpp; None: the
// one-sided contact law).
enum class ForceLaw : int { Linear = 0, Hertz = 1, Quadratic = 2, FiveHalves = 3, General = 4 };
enum class BondKind : int { None = 0, Fput = 1, Toda = 2, Morse = 3, LennardJones = 4 };

// A tag's law or bond as a type, defined beside each (kernels/laws/, kernels/bonds/).
template <ForceLaw L>
struct LawType;
template <BondKind B>
struct BondType;

struct FamilyInfo {
  const char* name;   // in `chainsim info`, CHAINSIM_FAMILIES and the kernels' labels
  ForceLaw law;       // the contact law (a bond's family: its striker's, which no scene offers)
  BondKind bond;      // None: a one-sided power-law contact
  int precompressed;  // a power law's variant: 1 precompressed, 0 free; -1 either (a bond's family)
  bool grain_masses;  // one mass per grain (the batch's accel_scale rows), else one per member
  bool lossy;         // [damping]: the lossy contact or bond and the on-site drag (Gear steps only)
};

// One entry a line, the name first: CMakeLists.txt reads the names from here. Per-grain masses
// and losses exist for Hertz and the general law only (a member with another exponent takes the
// general law's family there): that bounds the kernel count.
// clang-format off
inline constexpr FamilyInfo kFamilies[] = {
    // name                 law                   bond                      pre  grains  lossy
    {"paper",               ForceLaw::Hertz,      BondKind::None,           1,   false,  false},
    {"hertz_free",          ForceLaw::Hertz,      BondKind::None,           0,   false,  false},
    {"linear",              ForceLaw::Linear,     BondKind::None,           1,   false,  false},
    {"linear_free",         ForceLaw::Linear,     BondKind::None,           0,   false,  false},
    {"quadratic",           ForceLaw::Quadratic,  BondKind::None,           1,   false,  false},
    {"quadratic_free",      ForceLaw::Quadratic,  BondKind::None,           0,   false,  false},
    {"five_halves",         ForceLaw::FiveHalves, BondKind::None,           1,   false,  false},
    {"five_halves_free",    ForceLaw::FiveHalves, BondKind::None,           0,   false,  false},
    {"general",             ForceLaw::General,    BondKind::None,           1,   false,  false},
    {"general_free",        ForceLaw::General,    BondKind::None,           0,   false,  false},
    {"hertz_grains",        ForceLaw::Hertz,      BondKind::None,           1,   true,   false},
    {"hertz_grains_free",   ForceLaw::Hertz,      BondKind::None,           0,   true,   false},
    {"general_grains",      ForceLaw::General,    BondKind::None,           1,   true,   false},
    {"general_grains_free", ForceLaw::General,    BondKind::None,           0,   true,   false},
    {"hertz_lossy",         ForceLaw::Hertz,      BondKind::None,           1,   true,   true},
    {"hertz_lossy_free",    ForceLaw::Hertz,      BondKind::None,           0,   true,   true},
    {"general_lossy",       ForceLaw::General,    BondKind::None,           1,   true,   true},
    {"general_lossy_free",  ForceLaw::General,    BondKind::None,           0,   true,   true},
    {"fput",                ForceLaw::General,    BondKind::Fput,           -1,  true,   false},
    {"toda",                ForceLaw::General,    BondKind::Toda,           -1,  true,   false},
    {"morse",               ForceLaw::General,    BondKind::Morse,          -1,  true,   false},
    {"lennard_jones",       ForceLaw::General,    BondKind::LennardJones,   -1,  true,   false},
    {"fput_lossy",          ForceLaw::General,    BondKind::Fput,           -1,  true,   true},
    {"toda_lossy",          ForceLaw::General,    BondKind::Toda,           -1,  true,   true},
    {"morse_lossy",         ForceLaw::General,    BondKind::Morse,          -1,  true,   true},
    {"lennard_jones_lossy", ForceLaw::General,    BondKind::LennardJones,   -1,  true,   true},
};
// clang-format on
inline constexpr int kFamilyCount = int(sizeof(kFamilies) / sizeof(kFamilies[0]));

constexpr bool same_name(const char* a, const char* b) {
  while (*a && *a == *b) ++a, ++b;
  return *a == *b;
}

// A family's index by name, -1 if the table has none.
constexpr int family_index(const char* name) {
  for (int f = 0; f < kFamilyCount; ++f)
    if (same_name(kFamilies[f].name, name)) return f;
  return -1;
}

// CHAINSIM_FAMILIES=cover: the fewest families that still compile every law, every bond and each
// variant (free and precompressed, per-grain masses or not, lossy or not) at least once. Compile
// checks take it (CI's CUDA stage): an error in any of the kernels' code paths shows in one of
// these. CMakeLists.txt reads the names from here; the static_assert below proves the cover. The
// choice among covers of this size: the reference scenes' families (runs/; CI's Kokkos 3.4 stage
// compiles those the cover lacks: three, not six), and quadratic for the kernel tests' crowd on
// Serial (p = 2 under gravity).
inline constexpr const char* kCoverFamilies[] = {
    "paper", "linear_free", "quadratic", "five_halves_free",   "general", "hertz_grains_free", "hertz_lossy",
    "fput",  "toda",        "morse",     "lennard_jones_lossy"};

constexpr unsigned long long cover_bit(int k) { return 1ull << k; }

// What a family compiles, one bit each: its law (bits 0-15) or bond (16-31), its variant of
// precompression (32, 33), masses (34, 35) and losses (36, 37; a bond's: 38, 39).
constexpr unsigned long long code_paths(const FamilyInfo& i) {
  if (i.bond != BondKind::None) return cover_bit(16 + int(i.bond)) | cover_bit(i.lossy ? 39 : 38);
  return cover_bit(int(i.law)) | cover_bit(i.precompressed ? 33 : 32) | cover_bit(i.grain_masses ? 35 : 34) |
         cover_bit(i.lossy ? 37 : 36);
}

// Whether the cover reaches every code path some family of the table has.
constexpr bool cover_is_complete() {
  unsigned long long wanted = 0, reached = 0;
  for (const FamilyInfo& i : kFamilies) wanted |= code_paths(i);
  for (const char* name : kCoverFamilies) {
    const int f = family_index(name);
    if (f < 0) return false;
    reached |= code_paths(kFamilies[f]);
  }
  return reached == wanted;
}

// The family of a member's contact, precompression, masses and losses; -1 if none is compiled.
constexpr int find_family(ForceLaw law, BondKind bond, int precompressed, bool grain_masses, bool lossy) {
  for (int f = 0; f < kFamilyCount; ++f) {
    const FamilyInfo& i = kFamilies[f];
    if (i.bond == bond && (bond != BondKind::None || i.law == law) &&
        (i.precompressed < 0 || i.precompressed == precompressed) && i.grain_masses == grain_masses && i.lossy == lossy)
      return f;
  }
  return -1;
}

static_assert(cover_is_complete(), "kCoverFamilies misses a law, a bond or a variant of the table");

}  // namespace chainsim
