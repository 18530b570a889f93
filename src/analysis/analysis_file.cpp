// The /analysis group of a results file (`chainsim analyze`): written into a copy, which replaces the file.
#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "analysis/analysis.hpp"
#include "analysis/missing.hpp"
#include "analysis/model_analysis_file.hpp"
#include "chainsim_config.hpp"
#include "io/hdf5_file.hpp"
#include "io/hdf5_handles.hpp"
#include "io/output_files.hpp"

namespace chainsim {
namespace {

using namespace h5;  // NOLINT: the handle layer is this file's vocabulary

Handle analysis_group(hid_t loc, const std::string& name) { return create_group(loc, name, true); }

void doubles(hid_t loc, const std::string& name, const std::vector<hsize_t>& dims, const std::vector<double>& v) {
  const hsize_t total = element_count(dims);
  if (total != v.size()) fail("internal: " + name + " has the wrong size");
  Handle space = space_handle(H5Screate_simple(int(dims.size()), dims.data(), nullptr), "cannot create dataspace");
  // Per-grain tables are chunked by member and compressed.
  Handle dcpl = plist_handle(H5Pcreate(H5P_DATASET_CREATE), "cannot create dataset properties");
  if (dims.size() == 2 && dims[0] > 0 && dims[1] >= 64) {
    const hsize_t chunk[2] = {1, dims[1]};
    check(H5Pset_chunk(dcpl, 2, chunk), "cannot set chunking");
    if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) {
      check(H5Pset_shuffle(dcpl), "cannot set shuffle filter");
      check(H5Pset_deflate(dcpl, 4), "cannot set deflate filter");
    }
  }
  Handle dset = dataset_handle(H5Dcreate2(loc, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                               "cannot create " + name);
  if (total > 0)
    check(H5Dwrite(dset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "cannot write " + name);
}

// Fixed-length UTF-8, NUL-padded.
Handle analysis_string_type(std::size_t width) { return fixed_string_type(width, H5T_CSET_UTF8, H5T_STR_NULLPAD); }

// Strings are fixed-length (NUL-padded to the longest): variable-length ones live in HDF5's
// global heap, which is never freed when /analysis is replaced, so the file would grow with
// every analyze; fixed-length data returns to the file's free-space manager.
void strings(hid_t loc, const std::string& name, const std::vector<std::string>& v) {
  std::size_t width = 1;
  for (const auto& x : v) width = std::max(width, x.size());
  Handle type = analysis_string_type(width);
  const hsize_t n = v.size();
  Handle space = space_handle(H5Screate_simple(1, &n, nullptr), "cannot create dataspace");
  Handle dset = dataset_handle(H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                               "cannot create " + name);
  std::string packed(width * v.size(), '\0');
  for (std::size_t i = 0; i < v.size(); ++i) packed.replace(i * width, v[i].size(), v[i]);
  if (n > 0) check(H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, packed.data()), "cannot write " + name);
}

void fixed_string_attribute(hid_t loc, const char* name, const std::string& value) {
  Handle type = analysis_string_type(value.size());
  Handle space = space_handle(H5Screate(H5S_SCALAR), "cannot create dataspace");
  Handle attr = attribute_handle(H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT),
                                 std::string("cannot create attribute ") + name);
  check(H5Awrite(attr, type, value.c_str()), std::string("cannot write attribute ") + name);  // "" reads its NUL
}

// A scalar string dataset, for text too long for an attribute's 64 KB (the JSON).
void text_dataset(hid_t loc, const char* name, const std::string& value) {
  Handle type = analysis_string_type(value.size());
  Handle space = space_handle(H5Screate(H5S_SCALAR), "cannot create dataspace");
  Handle set = dataset_handle(H5Dcreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                              std::string("cannot create dataset ") + name);
  check(H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value.c_str()), std::string("cannot write ") + name);
}

// A member x L table of local exponents, NaN-padded; `field` 0: n_min, 1: n_max, 2: exponent, 3: error.
std::vector<double> local_table(const std::vector<const std::vector<LocalExponent>*>& rows, std::size_t L, int field) {
  std::vector<double> t(rows.size() * L, kNaN);
  for (std::size_t m = 0; m < rows.size(); ++m)
    for (std::size_t j = 0; j < rows[m]->size() && j < L; ++j) {
      const LocalExponent& e = (*rows[m])[j];
      t[m * L + j] = field == 0 ? e.n_min : field == 1 ? e.n_max : field == 2 ? e.exponent : e.exponent_error;
    }
  return t;
}

void write_locals(hid_t loc, const std::vector<const std::vector<LocalExponent>*>& rows) {
  std::size_t L = 0;
  for (const auto* r : rows) L = std::max(L, r->size());
  const std::vector<hsize_t> dims{rows.size(), L};
  doubles(loc, "local_n_min", dims, local_table(rows, L, 0));
  doubles(loc, "local_n_max", dims, local_table(rows, L, 1));
  doubles(loc, "local_exponent", dims, local_table(rows, L, 2));
  doubles(loc, "local_exponent_stderr", dims, local_table(rows, L, 3));
}

template <class Get>
std::vector<double> column(const Analysis& an, Get get) {
  std::vector<double> v;
  for (const auto& a : an.members) v.push_back(double(get(a)));
  return v;
}

// One value per member: the leading peak's fit, the regime, the local exponents.
void write_member_columns(hid_t g, const Analysis& an) {
  const hsize_t M = an.members.size();
  doubles(g, "v_i", {M}, column(an, [](const MemberAnalysis& a) { return a.v_i; }));
  doubles(g, "p", {M}, column(an, [](const MemberAnalysis& a) { return a.p; }));
  doubles(g, "exponent", {M}, column(an, [](const MemberAnalysis& a) { return a.peak.exponent; }));
  doubles(g, "exponent_stderr", {M}, column(an, [](const MemberAnalysis& a) { return a.peak.exponent_error; }));
  doubles(g, "exponent_systematic", {M}, column(an, [](const MemberAnalysis& a) { return a.systematic; }));
  doubles(g, "prefactor", {M}, column(an, [](const MemberAnalysis& a) { return a.peak.prefactor; }));
  doubles(g, "r2", {M}, column(an, [](const MemberAnalysis& a) { return a.peak.r2; }));
  std::vector<double> window;
  for (const auto& a : an.members) window.push_back(a.n_min), window.push_back(a.n_max);
  doubles(g, "window", {M, 2}, window);
  doubles(g, "usable_depth", {M}, column(an, [](const MemberAnalysis& a) { return a.usable_depth; }));
  std::vector<std::string> regime, status;
  for (const auto& a : an.members) regime.push_back(a.regime), status.push_back(a.status);
  strings(g, "regime", regime);
  strings(g, "status", status);
  doubles(g, "top_ratio", {M}, column(an, [](const MemberAnalysis& a) { return a.top_ratio; }));
  doubles(g, "crossover_depth", {M}, column(an, [](const MemberAnalysis& a) { return a.crossover_depth; }));
  doubles(g, "quasisolitary_fraction", {M},
          column(an, [](const MemberAnalysis& a) { return a.quasisolitary_fraction; }));
  std::vector<const std::vector<LocalExponent>*> rows;
  for (const auto& a : an.members) rows.push_back(&a.local);
  write_locals(g, rows);
}

// /analysis/properties/<law>: each signal property as a power law in depth.
void write_properties(hid_t g, const Analysis& an) {
  const hsize_t M = an.members.size();
  Handle props = analysis_group(g, "properties");
  const std::pair<const char*, DepthLaw MemberAnalysis::*> laws[] = {{"speed", &MemberAnalysis::speed},
                                                                     {"pulse_length", &MemberAnalysis::pulse_length},
                                                                     {"displacement", &MemberAnalysis::displacement},
                                                                     {"peak_velocity", &MemberAnalysis::peak_velocity}};
  for (const auto& [name, field] : laws) {
    Handle pg = analysis_group(props, name);
    std::vector<double> k, e, r2, spread, pl;
    std::vector<std::string> verdict;
    std::vector<const std::vector<LocalExponent>*> rows;
    for (const auto& a : an.members) {
      const DepthLaw& l = a.*field;
      k.push_back(l.fit.exponent), e.push_back(l.fit.exponent_error), r2.push_back(l.fit.r2);
      spread.push_back(l.local_spread), pl.push_back(l.power_law ? 1 : 0), verdict.push_back(l.verdict);
      rows.push_back(&l.local);
    }
    doubles(pg, "exponent", {M}, k);
    doubles(pg, "exponent_stderr", {M}, e);
    doubles(pg, "r2", {M}, r2);
    doubles(pg, "local_spread", {M}, spread);
    doubles(pg, "power_law", {M}, pl);
    strings(pg, "verdict", verdict);
    write_locals(pg, rows);
  }
}

// /analysis/profiles: speed and pulse length per grain (M x N, NaN where not measured).
void write_profiles(hid_t g, const Analysis& an) {
  const std::size_t M = an.members.size();
  std::size_t N = 0;
  for (const auto& a : an.members) N = std::max(N, a.speed_profile.size());
  Handle prof = analysis_group(g, "profiles");
  std::vector<double> c(M * N, kNaN), W(M * N, kNaN);
  for (std::size_t m = 0; m < M; ++m) {
    std::copy(an.members[m].speed_profile.begin(), an.members[m].speed_profile.end(), c.begin() + m * N);
    std::copy(an.members[m].length_profile.begin(), an.members[m].length_profile.end(), W.begin() + m * N);
  }
  doubles(prof, "speed", {M, N}, c);
  doubles(prof, "pulse_length", {M, N}, W);
}

void write_solitary(hid_t g, const Analysis& an) {
  const hsize_t M = an.members.size();
  Handle sol = analysis_group(g, "solitary");
  doubles(sol, "speed", {M}, column(an, [](const MemberAnalysis& a) { return a.solitary.speed; }));
  doubles(sol, "speed_stderr", {M}, column(an, [](const MemberAnalysis& a) { return a.solitary.speed_error; }));
  doubles(sol, "peak_velocity", {M}, column(an, [](const MemberAnalysis& a) { return a.solitary.peak_velocity; }));
  doubles(sol, "peak_variation", {M}, column(an, [](const MemberAnalysis& a) { return a.solitary.peak_variation; }));
  doubles(sol, "width", {M}, column(an, [](const MemberAnalysis& a) { return a.solitary.width; }));
}

// /analysis/depth: each member's asymptotic exponent (one value per member), and the properties at
// fixed depths against the kick (one row per law: chain, depth, property, regime).
void write_depth(hid_t g, const Analysis& an) {
  const hsize_t M = an.members.size();
  Handle dg = analysis_group(g, "depth");
  auto fit = [&](auto get) { return column(an, [&](const MemberAnalysis& a) { return get(a.asymptote.fit); }); };
  doubles(dg, "k_inf", {M}, fit([](const AsymptoticFit& f) { return f.k_inf; }));
  doubles(dg, "k_inf_error", {M}, column(an, [](const MemberAnalysis& a) { return a.asymptote.error; }));
  doubles(dg, "k_inf_stat", {M}, fit([](const AsymptoticFit& f) { return f.k_inf_error; }));
  doubles(dg, "k_inf_systematic", {M}, column(an, [](const MemberAnalysis& a) { return a.asymptote.systematic; }));
  doubles(dg, "first_octave", {M}, column(an, [](const MemberAnalysis& a) { return a.asymptote.first_octave; }));
  doubles(dg, "c", {M}, fit([](const AsymptoticFit& f) { return f.c; }));
  doubles(dg, "w", {M}, fit([](const AsymptoticFit& f) { return f.w; }));
  doubles(dg, "w_error", {M}, fit([](const AsymptoticFit& f) { return f.w_error; }));
  doubles(dg, "chi2_dof", {M}, fit([](const AsymptoticFit& f) { return f.chi2_dof; }));
  doubles(dg, "drift_chi2_dof", {M}, fit([](const AsymptoticFit& f) { return f.drift_chi2_dof; }));
  doubles(dg, "settle_depth", {M}, fit([](const AsymptoticFit& f) { return f.settle_depth; }));
  doubles(dg, "accepted", {M}, column(an, [](const MemberAnalysis& a) { return a.asymptote.accepted ? 1.0 : 0.0; }));
  doubles(dg, "settled_from", {M}, column(an, [](const MemberAnalysis& a) { return a.asymptote.settled_from; }));
  doubles(dg, "wkb", {M}, column(an, [](const MemberAnalysis& a) { return a.asymptote.wkb; }));
  std::vector<std::string> verdict;
  for (const auto& a : an.members) verdict.push_back(a.asymptote.verdict);
  strings(dg, "verdict", verdict);
  write_scalar_attribute(dg, "settle_tolerance", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, kSettleTolerance);

  Handle kg = analysis_group(dg, "kick_scaling");
  std::vector<double> p, depth, k, e, a, spread, last, pl, ex, cnt;
  std::vector<std::string> property, regime;
  for (const auto& c : an.kick_scaling)
    for (const auto& l : c.laws) {
      p.push_back(c.p), depth.push_back(l.depth), k.push_back(l.fit.exponent), e.push_back(l.fit.exponent_error);
      a.push_back(l.fit.prefactor), spread.push_back(l.local_spread), last.push_back(l.last_slope);
      pl.push_back(l.power_law ? 1 : 0);
      ex.push_back(l.expected), cnt.push_back(double(l.members.size()));
      property.push_back(l.property), regime.push_back(l.regime);
    }
  const hsize_t L = p.size();
  doubles(kg, "p", {L}, p);
  doubles(kg, "depth", {L}, depth);
  strings(kg, "property", property);
  strings(kg, "regime", regime);
  doubles(kg, "exponent", {L}, k);
  doubles(kg, "exponent_stderr", {L}, e);
  doubles(kg, "prefactor", {L}, a);
  doubles(kg, "local_spread", {L}, spread);
  doubles(kg, "last_slope", {L}, last);
  doubles(kg, "power_law", {L}, pl);
  doubles(kg, "expected", {L}, ex);
  doubles(kg, "members", {L}, cnt);
}

void write_scalings(hid_t g, const char* name, const std::vector<ChainScaling>& list) {
  Handle sg = analysis_group(g, name);
  std::vector<double> p, k, e, a, ex, cnt;
  for (const auto& c : list) {
    p.push_back(c.p), k.push_back(c.fit.exponent), e.push_back(c.fit.exponent_error), a.push_back(c.fit.prefactor);
    ex.push_back(c.expected), cnt.push_back(double(c.members.size()));
  }
  const hsize_t G = list.size();
  doubles(sg, "p", {G}, p);
  doubles(sg, "exponent", {G}, k);
  doubles(sg, "exponent_stderr", {G}, e);
  doubles(sg, "prefactor", {G}, a);
  doubles(sg, "expected", {G}, ex);
  doubles(sg, "members", {G}, cnt);
}

void write_analysis_group(const Analysis& an, hid_t file) {
  Handle g = analysis_group(file, "analysis");
  text_dataset(g, "json", analysis_json(an));
  fixed_string_attribute(g, "chainsim_version", CHAINSIM_VERSION);
  fixed_string_attribute(
      g, "description",
      "chainsim analyze: leading-peak power law per member (window, local exponents over octaves), "
      "regime from /pulse/max_compression, signal properties as power laws in depth; see src/analysis/analysis.hpp");
  write_member_columns(g, an);
  write_properties(g, an);
  write_depth(g, an);
  write_profiles(g, an);
  write_solitary(g, an);
  write_scalings(g, "crossover_scaling", an.crossover);
  write_scalings(g, "solitary_scaling", an.solitary);
  write_model_analysis(g, an);
}

// A copy of the results file without its /analysis, built in memory (core driver): every root
// attribute, and every other root object by H5Ocopy (chunks copied as they are, not recompressed).
Handle copy_without_analysis(hid_t src) {
  Handle fapl = in_memory_file_access();
  Handle dst = file_handle(H5Fcreate("analysis-copy", H5F_ACC_TRUNC, H5P_DEFAULT, fapl), "cannot create the copy");
  auto copy_attribute = [](hid_t loc, const char* name, const H5A_info_t*, void* to) -> herr_t {
    const hid_t attr = H5Aopen(loc, name, H5P_DEFAULT);
    if (attr < 0) return -1;
    Handle a(attr, H5Aclose), type(H5Aget_type(attr), H5Tclose), space(H5Aget_space(attr), H5Sclose);
    if (type < 0 || space < 0) return -1;
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    if (n < 0) return -1;
    std::vector<unsigned char> buf(std::size_t(n) * H5Tget_size(type) + 1);
    if (H5Aread(attr, type, buf.data()) < 0) return -1;
    Handle copy(H5Acreate2(*static_cast<hid_t*>(to), name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    const herr_t written = copy < 0 ? -1 : H5Awrite(copy, type, buf.data());
    if (H5Tdetect_class(type, H5T_VLEN) > 0 || H5Tis_variable_str(type) > 0)
      H5Dvlen_reclaim(type, space, H5P_DEFAULT, buf.data());
    return written < 0 ? -1 : 0;
  };
  hid_t to = dst;
  check(H5Aiterate2(src, H5_INDEX_NAME, H5_ITER_INC, nullptr, copy_attribute, &to), "cannot copy the root attributes");
  auto copy_object = [](hid_t loc, const char* name, const H5L_info_t*, void* to) -> herr_t {
    if (std::string(name) == "analysis") return 0;
    return H5Ocopy(loc, name, *static_cast<hid_t*>(to), name, H5P_DEFAULT, H5P_DEFAULT) < 0 ? -1 : 0;
  };
  check(H5Literate(src, H5_INDEX_NAME, H5_ITER_INC, nullptr, copy_object, &to), "cannot copy the results");
  return dst;
}

}  // namespace

// The file with the new /analysis replaces the old one whole (PATH.tmp, flushed, renamed):
// an interrupted or failed analyze leaves the results as they were, and a repeated one does
// not grow the file. PATH.lock keeps a run on the same path from replacing it meanwhile.
// The copy reads all of the old file (an old /analysis included), which a damaged file can make
// libhdf5 crash on: it is built in a child (read_isolated), and only its bytes come back.
void write_analysis(const Analysis& an, const std::string& path) {
  const FileLock lock(path, "", "wait for it to end, then analyze");
  write_analysis_held(an, path);
}

void write_analysis_held(const Analysis& an, const std::string& path) {
  const std::string image = read_isolated(path, [&] {
    QuietErrors quiet;
    try {
      Handle src =
          file_handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), "cannot open for writing the analysis");
      Handle file = copy_without_analysis(src);
      write_analysis_group(an, file);
      const std::vector<unsigned char> bytes = file_image(file);
      return std::string(bytes.begin(), bytes.end());
    } catch (const Failure& e) {
      throw FileError(path + ": " + e.what());
    }
  });
  replace_file(path, path + ".tmp", std::vector<unsigned char>(image.begin(), image.end()));
}

}  // namespace chainsim
