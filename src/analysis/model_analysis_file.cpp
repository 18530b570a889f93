// /analysis/models (see model_analysis_file.hpp): 1-D datasets of M values, NaN where not measured.
#include "analysis/model_analysis_file.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include "analysis/analysis.hpp"
#include "io/hdf5_handles.hpp"

namespace chainsim {
namespace {

using namespace h5;  // NOLINT: the handle layer is this file's vocabulary

void doubles(hid_t loc, const char* name, const std::vector<double>& v) {
  const hsize_t n = v.size();
  Handle space = space_handle(H5Screate_simple(1, &n, nullptr), "cannot create dataspace");
  Handle dset = dataset_handle(H5Dcreate2(loc, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                               std::string("cannot create ") + name);
  if (n > 0)
    check(H5Dwrite(dset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()),
          std::string("cannot write ") + name);
}

// Fixed-length UTF-8, NUL-padded to the longest, as the rest of /analysis (no global heap).
void strings(hid_t loc, const char* name, const std::vector<std::string>& v) {
  std::size_t width = 1;
  for (const auto& x : v) width = std::max(width, x.size());
  Handle type = fixed_string_type(width, H5T_CSET_UTF8, H5T_STR_NULLPAD);
  const hsize_t n = v.size();
  Handle space = space_handle(H5Screate_simple(1, &n, nullptr), "cannot create dataspace");
  Handle dset = dataset_handle(H5Dcreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                               std::string("cannot create ") + name);
  std::string packed(width * v.size(), '\0');
  for (std::size_t i = 0; i < v.size(); ++i) packed.replace(i * width, v[i].size(), v[i]);
  if (n > 0)
    check(H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, packed.data()), std::string("cannot write ") + name);
}

template <class Get>
std::vector<double> model_column(const Analysis& an, Get get) {
  std::vector<double> v;
  for (const auto& a : an.members) v.push_back(double(get(a.model)));
  return v;
}

}  // namespace

void write_model_analysis(hid_t analysis_group, const Analysis& an) {
  Handle g = create_group(analysis_group, "models", true);
  std::vector<std::string> potential, bottom, skipped;
  for (const auto& a : an.members) {
    potential.push_back(a.model.spec.potential);
    bottom.push_back(a.model.spec.bottom);
    std::string s;
    for (const auto& k : a.model.skipped) s += (s.empty() ? "" : "; ") + k.law + ": " + k.reason;
    skipped.push_back(s);
  }
  strings(g, "potential", potential);
  strings(g, "bottom", bottom);
  strings(g, "skipped_laws", skipped);
  using M = const MemberModel&;
  doubles(g, "far_peak_force", model_column(an, [](M m) { return m.far_end.peak_force; }));
  doubles(g, "far_static_force", model_column(an, [](M m) { return m.far_end.static_force; }));
  doubles(g, "far_arrival_time", model_column(an, [](M m) { return m.far_end.arrival_time; }));
  doubles(g, "far_energy", model_column(an, [](M m) { return m.far_end.transmitted_energy; }));
  doubles(g, "input_energy", model_column(an, [](M m) { return m.far_end.input_energy; }));
  doubles(g, "far_energy_fraction", model_column(an, [](M m) { return m.far_end.transmitted_fraction; }));
  doubles(g, "striker_restitution", model_column(an, [](M m) { return m.has_striker ? m.striker.restitution : NAN; }));
  doubles(g, "striker_separation_time",
          model_column(an, [](M m) { return m.has_striker ? m.striker.separation_time : NAN; }));
  doubles(g, "striker_separated_after",
          model_column(an, [](M m) { return m.has_striker ? m.striker.separated_after : NAN; }));
  doubles(g, "striker_separated_by",
          model_column(an, [](M m) { return m.has_striker ? m.striker.separated_by : NAN; }));
  doubles(g, "striker_handed_energy",
          model_column(an, [](M m) { return m.has_striker ? m.striker.handed_energy : NAN; }));
  doubles(g, "striker_handed_fraction",
          model_column(an, [](M m) { return m.has_striker ? m.striker.handed_fraction : NAN; }));
  doubles(g, "striker_contacts",
          model_column(an, [](M m) { return m.has_striker ? double(m.striker.contacts) : NAN; }));
  doubles(g, "dissipated", model_column(an, [](M m) { return m.has_losses ? m.losses.dissipated : NAN; }));
  doubles(g, "dissipated_fraction", model_column(an, [](M m) { return m.has_losses ? m.losses.fraction : NAN; }));
  doubles(g, "drive_work", model_column(an, [](M m) { return m.has_drive ? m.drive.work : NAN; }));
  doubles(g, "toda_exact_speed", model_column(an, [](M m) { return m.toda ? m.soliton.exact_speed : NAN; }));
  doubles(g, "toda_speed_error", model_column(an, [](M m) { return m.toda ? m.soliton.relative_error : NAN; }));
}

}  // namespace chainsim
