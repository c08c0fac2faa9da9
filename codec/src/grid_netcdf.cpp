// netCDF lat/lon grid input (CF conventions); the layout and sampling shared by every grid reader
// are in grid.cpp.
//
// The reader normalises every orientation the wild produces (descending latitudes, -180..180 or
// shifted longitudes, a duplicated wrap column) into one layout, so sampling has a single code path.
#include "lodglobe/grid.hpp"

#include "grid_layout.hpp"

#include <netcdf.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace lodglobe {
namespace {

using namespace grid_detail;

// Rows are read in blocks of about this many values to bound the double-precision staging buffer.
constexpr size_t kBlockValues = size_t{1} << 22;
constexpr size_t kMaxAttrLen = size_t{1} << 20;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

// Walks a netCDF-3 header (CDF-1, CDF-2, CDF-5; big-endian counts and names) and checks every count
// against the bytes left in the file. libnetcdf 4.9 trusts these counts: a corrupt variable count
// makes it allocate gigabytes and then crash in its own clean-up, so the header is vetted first.
class ClassicHeaderCheck {
 public:
  ClassicHeaderCheck(const std::string& path, uint64_t size) : path_(path), size_(size) {
    in_.open(path, std::ios::binary);
  }

  void run() {
    unsigned char magic[4];
    if (!in_.read(reinterpret_cast<char*>(magic), 4)) return;  // too short to be classic: let nc_open judge
    if (magic[0] != 'C' || magic[1] != 'D' || magic[2] != 'F') return;
    version_ = magic[3];
    if (version_ != 1 && version_ != 2 && version_ != 5) fail("unknown netCDF-3 version byte " + std::to_string(version_));
    pos_ = 4;
    wide_ = version_ == 5;
    count("the record count", 0);  // numrecs (may be the streaming marker: any value is fine)
    // Minimum encoded sizes: dimension = name + length; variable = name + rank + empty attribute list +
    // type + vsize + begin.
    const uint64_t ndims = list(0x0A, "dimension", wide_ ? 20 : 12);
    for (uint64_t d = 0; d < ndims; ++d) name("dimension name"), count("a dimension length", 0);
    attributes("global attribute");
    const uint64_t nvars = list(0x0B, "variable", wide_ ? 52 : version_ == 2 ? 36 : 32);
    for (uint64_t v = 0; v < nvars; ++v) {
      name("variable name");
      const uint64_t rank = count("a variable rank", wide_ ? 8 : 4);
      if (rank > NC_MAX_VAR_DIMS) fail("a variable has " + std::to_string(rank) + " dimensions");
      for (uint64_t k = 0; k < rank; ++k)
        if (count("a dimension id", 0) >= ndims) fail("a variable refers to a dimension that does not exist");
      attributes("variable attribute");
      type();
      count("a variable size", 0);
      skip(version_ == 1 ? 4 : 8, "a data offset");
    }
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError("'" + path_ + "' is not a valid netCDF-3 file: " + what + " (header byte " + std::to_string(pos_) +
                     "); the file is corrupt or truncated");
  }
  uint64_t read_be(size_t n, const char* what) {
    unsigned char b[8] = {};
    if (pos_ + n > size_ || !in_.read(reinterpret_cast<char*>(b), static_cast<std::streamsize>(n)))
      fail(std::string("the header ends inside ") + what);
    pos_ += n;
    uint64_t v = 0;
    for (size_t i = 0; i < n; ++i) v = v << 8 | b[i];
    return v;
  }
  void skip(uint64_t n, const char* what) {
    if (n > size_ - pos_) fail(std::string("the header ends inside ") + what);
    in_.seekg(static_cast<std::streamoff>(n), std::ios::cur);
    pos_ += n;
  }
  // A count or size field; when min_item > 0, that many items of min_item bytes must fit in the file.
  uint64_t count(const char* what, uint64_t min_item) {
    const uint64_t v = read_be(wide_ ? 8 : 4, what);
    if (min_item && v > (size_ - pos_) / min_item) fail(std::string(what) + " of " + std::to_string(v) + " exceeds the file size");
    return v;
  }
  uint64_t list(uint32_t tag, const char* what, uint64_t min_item) {
    const uint64_t t = read_be(4, "a list tag");
    const uint64_t n = count("a list length", 0);
    if (t == 0 && n == 0) return 0;  // ABSENT
    if (t != tag) fail(std::string("bad tag for the ") + what + " list");
    if (n > (size_ - pos_) / min_item) fail(std::string("a ") + what + " count of " + std::to_string(n) + " exceeds the file size");
    return n;
  }
  void name(const char* what) {
    const uint64_t n = count(what, 0);
    if (n == 0 || n > NC_MAX_NAME) fail(std::string("a ") + what + " of length " + std::to_string(n));
    skip((n + 3) / 4 * 4, what);
  }
  size_t type() {
    const uint64_t t = read_be(4, "a type");
    static const size_t sizes[] = {0, 1, 1, 2, 4, 4, 8, 1, 2, 4, 8, 8};
    if (t < 1 || t > (version_ == 5 ? 11u : 6u)) fail("unknown type code " + std::to_string(t));
    return sizes[t];
  }
  void attributes(const char* what) {
    const uint64_t n = list(0x0C, what, wide_ ? 24 : 16);  // name + type + length
    for (uint64_t a = 0; a < n; ++a) {
      name("attribute name");
      const size_t tsize = type();
      const uint64_t len = count("an attribute length", tsize);
      skip((len * tsize + 3) / 4 * 4, "an attribute value");
    }
  }

  std::string path_;
  uint64_t size_ = 0, pos_ = 0;
  std::ifstream in_;
  int version_ = 0;
  bool wide_ = false;
};

// Owns an open netCDF id; every library failure becomes an InputError naming the file.
class NcFile {
 public:
  explicit NcFile(const std::string& path) : path_(path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
      throw InputError("no such file '" + path + "'; give the path of a netCDF file (.nc, .cdf)");
    if (std::filesystem::is_directory(path, ec))
      throw InputError("'" + path + "' is a directory; give the path of a netCDF file (.nc, .cdf)");
    const uint64_t size = std::filesystem::file_size(path, ec);
    if (!ec) ClassicHeaderCheck(path, size).run();
    const int st = nc_open(path.c_str(), NC_NOWRITE, &id_);
    if (st != NC_NOERR)
      throw InputError("cannot open '" + path + "' as netCDF: " + nc_strerror(st) +
                       "; check that it is a complete netCDF-3 or netCDF-4 file (a GTX grid is read as such when its name ends in .gtx)");
  }
  ~NcFile() { nc_close(id_); }
  NcFile(const NcFile&) = delete;
  NcFile& operator=(const NcFile&) = delete;

  int id() const { return id_; }
  const std::string& path() const { return path_; }

  void check(int status, const std::string& what) const {
    if (status != NC_NOERR)
      throw InputError("netCDF error in '" + path_ + "' while " + what + ": " + nc_strerror(status) +
                       "; the file may be truncated or corrupt");
  }

 private:
  std::string path_;
  int id_ = -1;
};

struct VarInfo {
  int id = -1;
  std::string name;
  nc_type type = NC_NAT;
  std::vector<int> dims;
};

struct DimInfo {
  std::string name;
  size_t len = 0;
};

DimInfo dim_info(const NcFile& f, int dimid) {
  char name[NC_MAX_NAME + 1] = {};
  DimInfo d;
  f.check(nc_inq_dim(f.id(), dimid, name, &d.len), "reading dimension " + std::to_string(dimid));
  d.name = name;
  return d;
}

VarInfo var_info(const NcFile& f, int varid) {
  char name[NC_MAX_NAME + 1] = {};
  int ndims = 0;
  VarInfo v;
  v.id = varid;
  f.check(nc_inq_var(f.id(), varid, name, &v.type, &ndims, nullptr, nullptr),
          "reading variable " + std::to_string(varid));
  if (ndims < 0 || ndims > NC_MAX_VAR_DIMS)
    throw InputError("variable '" + std::string(name) + "' in '" + f.path() + "' has an invalid rank");
  v.dims.resize(static_cast<size_t>(ndims));
  if (ndims > 0) f.check(nc_inq_vardimid(f.id(), varid, v.dims.data()), "reading variable dimensions");
  v.name = name;
  return v;
}

std::vector<VarInfo> all_vars(const NcFile& f) {
  int n = 0;
  f.check(nc_inq_nvars(f.id(), &n), "listing variables");
  std::vector<VarInfo> out;
  for (int i = 0; i < n; ++i) out.push_back(var_info(f, i));
  return out;
}

// A coordinate variable is 1-D and named like its dimension (NUG/CF).
bool is_coordinate(const NcFile& f, const VarInfo& v) {
  return v.dims.size() == 1 && dim_info(f, v.dims[0]).name == v.name;
}

bool is_candidate(const NcFile& f, const VarInfo& v) {
  return v.dims.size() >= 2 && !is_coordinate(f, v) && v.type != NC_CHAR && v.type != NC_STRING;
}

std::optional<std::string> text_att(const NcFile& f, int varid, const char* name) {
  nc_type type = NC_NAT;
  size_t len = 0;
  if (nc_inq_att(f.id(), varid, name, &type, &len) != NC_NOERR) return std::nullopt;
  if (type == NC_CHAR && len <= kMaxAttrLen) {
    std::string s(len, '\0');
    if (len && nc_get_att_text(f.id(), varid, name, s.data()) != NC_NOERR) return std::nullopt;
    while (!s.empty() && (s.back() == '\0' || s.back() == ' ')) s.pop_back();
    return s;
  }
  if (type == NC_STRING && len == 1) {
    char* p = nullptr;
    if (nc_get_att_string(f.id(), varid, name, &p) != NC_NOERR) return std::nullopt;
    std::string s = p ? p : "";
    nc_free_string(1, &p);
    return s;
  }
  return std::nullopt;
}

bool is_numeric(nc_type t) { return t >= NC_BYTE && t <= NC_UINT64 && t != NC_CHAR; }

// A numeric attribute converted to double, with its stored type (NC_NAT when absent).
struct NumAtt {
  std::vector<double> values;
  nc_type type = NC_NAT;
};

NumAtt num_att(const NcFile& f, int varid, const char* name) {
  NumAtt a;
  size_t len = 0;
  if (nc_inq_att(f.id(), varid, name, &a.type, &len) != NC_NOERR) return {};
  if (!is_numeric(a.type) || len == 0 || len > 1024) return {};
  a.values.resize(len);
  if (nc_get_att_double(f.id(), varid, name, a.values.data()) != NC_NOERR) return {};
  return a;
}

enum class Axis { none, lat, lon };

// CF: standard_name first, then the degree units, then the axis attribute, then the usual names.
Axis classify(const NcFile& f, const VarInfo& coord) {
  if (auto sn = text_att(f, coord.id, "standard_name")) {
    const std::string s = lower(*sn);
    if (s == "latitude") return Axis::lat;
    if (s == "longitude") return Axis::lon;
  }
  if (auto u = text_att(f, coord.id, "units")) {
    const std::string s = lower(*u);
    for (const char* n : {"degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn"})
      if (s == n) return Axis::lat;
    for (const char* e : {"degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese"})
      if (s == e) return Axis::lon;
  }
  if (auto ax = text_att(f, coord.id, "axis")) {
    const std::string s = lower(*ax);
    if (s == "y") return Axis::lat;
    if (s == "x") return Axis::lon;
  }
  const std::string n = lower(coord.name);
  if (n == "lat" || n == "latitude") return Axis::lat;
  if (n == "lon" || n == "longitude") return Axis::lon;
  return Axis::none;
}

std::vector<double> read_coord(const NcFile& f, const VarInfo& coord, size_t len) {
  if (!is_numeric(coord.type))
    throw InputError("coordinate variable '" + coord.name + "' in '" + f.path() + "' is not numeric");
  std::vector<double> v(len);
  f.check(nc_get_var_double(f.id(), coord.id, v.data()), "reading coordinate variable '" + coord.name + "'");
  for (size_t i = 0; i < len; ++i)
    if (!std::isfinite(v[i]))
      throw InputError("coordinate variable '" + coord.name + "' in '" + f.path() + "' has a non-finite value at index " +
                       std::to_string(i) + "; coordinates must be finite");
  return v;
}


double default_fill(nc_type t) {
  switch (t) {
    case NC_SHORT: return NC_FILL_SHORT;
    case NC_INT: return NC_FILL_INT;
    case NC_FLOAT: return NC_FILL_FLOAT;
    case NC_DOUBLE: return NC_FILL_DOUBLE;
    case NC_USHORT: return NC_FILL_USHORT;
    case NC_UINT: return NC_FILL_UINT;
    case NC_INT64: return static_cast<double>(NC_FILL_INT64);
    case NC_UINT64: return static_cast<double>(NC_FILL_UINT64);
    default: return std::numeric_limits<double>::quiet_NaN();  // bytes have no default fill (NUG)
  }
}

// Decides which raw values are missing. Fill and missing values compare in the stored type;
// valid_* compare in the stored type when the attribute has that type, unpacked otherwise (NUG).
struct MissingRule {
  std::vector<double> sentinels;
  bool as_float = false;
  double raw_min = -INFINITY, raw_max = INFINITY;
  double unpacked_min = -INFINITY, unpacked_max = INFINITY;

  bool raw_missing(double raw) const {
    if (std::isnan(raw)) return true;
    for (double s : sentinels)
      if (as_float ? static_cast<float>(raw) == static_cast<float>(s) : raw == s) return true;
    return raw < raw_min || raw > raw_max;
  }
  bool unpacked_missing(double u) const { return u < unpacked_min || u > unpacked_max; }
};

MissingRule missing_rule(const NcFile& f, const VarInfo& v) {
  MissingRule rule;
  rule.as_float = v.type == NC_FLOAT;
  const NumAtt fill = num_att(f, v.id, "_FillValue");
  if (!fill.values.empty()) rule.sentinels.push_back(fill.values[0]);
  else if (!std::isnan(default_fill(v.type))) rule.sentinels.push_back(default_fill(v.type));
  const NumAtt mv = num_att(f, v.id, "missing_value");
  rule.sentinels.insert(rule.sentinels.end(), mv.values.begin(), mv.values.end());
  auto bound = [&](const NumAtt& a, size_t k, bool is_min) {
    if (a.values.size() <= k) return;
    double& target = a.type == v.type ? (is_min ? rule.raw_min : rule.raw_max)
                                      : (is_min ? rule.unpacked_min : rule.unpacked_max);
    target = a.values[k];
  };
  const NumAtt range = num_att(f, v.id, "valid_range");
  if (range.values.size() >= 2) bound(range, 0, true), bound(range, 1, false);
  bound(num_att(f, v.id, "valid_min"), 0, true);
  bound(num_att(f, v.id, "valid_max"), 0, false);
  return rule;
}

// A lower bound on the size of a netCDF-3 file (CDF-1, CDF-2, CDF-5), rebuilt from what the library
// reports: the header's exact encoding plus every variable's unpadded data. netCDF-3 reads past the
// end of a truncated file as zeros without an error, so this is the only way to notice truncation.
uint64_t classic_min_bytes(const NcFile& f, int format) {
  const bool cdf5 = format == NC_FORMAT_CDF5;
  const uint64_t count_bytes = cdf5 ? 8 : 4;  // element counts, dimension lengths, vsize
  auto pad4 = [](uint64_t n) { return (n + 3) / 4 * 4; };
  auto name_bytes = [&](const std::string& n) { return count_bytes + pad4(n.size()); };
  auto type_bytes = [&](nc_type t) {
    size_t size = 0;
    f.check(nc_inq_type(f.id(), t, nullptr, &size), "reading a type");
    return static_cast<uint64_t>(size);
  };
  auto att_list_bytes = [&](int varid, int natts) {
    uint64_t b = 4 + count_bytes;  // tag (or ABSENT) and count
    for (int a = 0; a < natts; ++a) {
      char name[NC_MAX_NAME + 1] = {};
      nc_type t = NC_NAT;
      size_t len = 0;
      f.check(nc_inq_attname(f.id(), varid, a, name), "reading an attribute name");
      f.check(nc_inq_att(f.id(), varid, name, &t, &len), "reading an attribute");
      b += name_bytes(name) + 4 + count_bytes + pad4(len * type_bytes(t));
    }
    return b;
  };
  int ndims = 0, nvars = 0, ngatts = 0, unlim = -1;
  f.check(nc_inq(f.id(), &ndims, &nvars, &ngatts, &unlim), "reading the header");
  size_t numrecs = 0;
  if (unlim >= 0) f.check(nc_inq_dimlen(f.id(), unlim, &numrecs), "reading the record count");
  uint64_t bytes = 4 + count_bytes;  // magic, numrecs
  bytes += 4 + count_bytes;          // dimension list tag and count
  for (int d = 0; d < ndims; ++d) bytes += name_bytes(dim_info(f, d).name) + count_bytes;
  bytes += att_list_bytes(NC_GLOBAL, ngatts);
  bytes += 4 + count_bytes;  // variable list tag and count
  for (int v = 0; v < nvars; ++v) {
    const VarInfo var = var_info(f, v);
    int natts = 0;
    f.check(nc_inq_varnatts(f.id(), v, &natts), "reading variable attributes");
    bytes += name_bytes(var.name) + count_bytes + count_bytes * var.dims.size() + att_list_bytes(v, natts) + 4 +
             count_bytes + (format == NC_FORMAT_CLASSIC ? 4 : 8);
    uint64_t values = 1;
    for (int d : var.dims) values *= d == unlim ? numrecs : dim_info(f, d).len;
    bytes += values * type_bytes(var.type);
  }
  return bytes;
}

// The axis of a dimension, judged by its coordinate variable (none without one).
Axis dim_axis(const NcFile& f, int dimid) {
  int cid = -1;
  if (nc_inq_varid(f.id(), dim_info(f, dimid).name.c_str(), &cid) != NC_NOERR) return Axis::none;
  const VarInfo c = var_info(f, cid);
  return c.dims.size() == 1 && c.dims[0] == dimid ? classify(f, c) : Axis::none;
}

bool spans_lat_lon(const NcFile& f, const VarInfo& v) {
  bool lat = false, lon = false;
  for (int d : v.dims) {
    const Axis a = dim_axis(f, d);
    lat |= a == Axis::lat;
    lon |= a == Axis::lon;
  }
  return lat && lon;
}

// Chooses the variable named in the spec, or the only candidate when none is named.
VarInfo choose_variable(const NcFile& f, const std::string& name) {
  const std::vector<VarInfo> vars = all_vars(f);
  std::vector<std::string> candidates;
  for (const VarInfo& v : vars)
    if (is_candidate(f, v)) candidates.push_back(v.name);
  const std::string avail = candidates.empty() ? "none (no variable has 2 or more dimensions)" : join(candidates, ", ");
  if (name.empty()) {
    // Prefer the variables that span both a latitude and a longitude dimension, so that bounds
    // variables (lat_bnds(lat, nv), time_bnds...) do not make a CF file ambiguous.
    std::vector<const VarInfo*> gridded;
    for (const VarInfo& v : vars)
      if (is_candidate(f, v) && spans_lat_lon(f, v)) gridded.push_back(&v);
    if (gridded.size() == 1) return *gridded.front();
    if (candidates.size() == 1)
      for (const VarInfo& v : vars)
        if (v.name == candidates[0]) return v;
    throw InputError("'" + f.path() + "' has " + std::to_string(candidates.size()) +
                     " grid variables; choose one with FILE:VAR; available: " + avail);
  }
  for (const VarInfo& v : vars)
    if (v.name == name) {
      if (!is_numeric(v.type))
        throw InputError("variable '" + name + "' in '" + f.path() + "' is not numeric; available: " + avail);
      if (v.dims.size() < 2)
        throw InputError("variable '" + name + "' in '" + f.path() + "' has " + std::to_string(v.dims.size()) +
                         " dimension(s), a grid needs latitude and longitude; available: " + avail);
      return v;
    }
  throw InputError("unknown variable '" + name + "' in '" + f.path() + "'; available: " + avail);
}

}  // namespace


std::vector<std::string> list_variables(const std::string& path) {
  NcFile f(path);
  std::vector<std::string> out;
  for (const VarInfo& v : all_vars(f))
    if (is_candidate(f, v)) out.push_back(v.name);
  return out;
}

LatLonGrid read_netcdf_grid(const GridSpec& spec, const MissingPolicy& policy) {
  NcFile f(spec.path);
  const VarInfo var = choose_variable(f, spec.variable);
  const std::string where = "variable '" + var.name + "' in '" + f.path() + "'";

  // Find the latitude and longitude dimensions through their coordinate variables.
  int lat_pos = -1, lon_pos = -1;
  std::vector<int> extra;  // positions of the other dimensions, in file order
  std::vector<std::string> dim_desc;
  std::vector<DimInfo> dims;
  for (size_t k = 0; k < var.dims.size(); ++k) {
    dims.push_back(dim_info(f, var.dims[k]));
    dim_desc.push_back(dims.back().name + "(" + std::to_string(dims.back().len) + ")");
  }
  VarInfo lat_var, lon_var;
  for (size_t k = 0; k < var.dims.size(); ++k) {
    Axis axis = Axis::none;
    int cid = -1;
    if (nc_inq_varid(f.id(), dims[k].name.c_str(), &cid) == NC_NOERR) {
      const VarInfo c = var_info(f, cid);
      if (c.dims.size() == 1 && c.dims[0] == var.dims[k]) {
        axis = classify(f, c);
        if (axis == Axis::lat) lat_var = c;
        if (axis == Axis::lon) lon_var = c;
      }
    }
    const std::string lname = lower(dims[k].name);
    if (axis == Axis::none && cid < 0 && (lname == "lat" || lname == "latitude" || lname == "lon" || lname == "longitude"))
      throw InputError(where + ": dimension '" + dims[k].name + "' has no coordinate variable, so its " +
                       "values are unknown; add a 1-D variable '" + dims[k].name + "' holding them");
    const int pos = static_cast<int>(k);
    if (axis == Axis::lat && lat_pos < 0) lat_pos = pos;
    else if (axis == Axis::lon && lon_pos < 0) lon_pos = pos;
    else if (axis != Axis::none)
      throw InputError(where + " has two " + (axis == Axis::lat ? "latitude" : "longitude") + " dimensions (" +
                       join(dim_desc, ", ") + "); lodglobe needs exactly one of each");
    else extra.push_back(pos);
  }
  if (lat_pos < 0 || lon_pos < 0)
    throw InputError(where + " has no " + std::string(lat_pos < 0 ? "latitude" : "longitude") + " dimension (dimensions: " +
                     join(dim_desc, ", ") + "); lodglobe needs a regular grid whose lat/lon dimensions have CF " +
                     "coordinate variables (units degrees_north/degrees_east, standard_name or axis)");

  // Indices for the other dimensions (time, depth...): default 0, each within its range.
  if (spec.index.size() > extra.size()) {
    std::vector<std::string> ex;
    for (int p : extra) ex.push_back(dim_desc[static_cast<size_t>(p)]);
    throw InputError(where + " has " + std::to_string(extra.size()) + " non-lat/lon dimension(s)" +
                     (ex.empty() ? std::string() : " (" + join(ex, ", ") + ")") + " but " +
                     std::to_string(spec.index.size()) + " indices were given; give at most " +
                     std::to_string(extra.size()) + (extra.empty() ? " (drop the :INDEX part)" : ""));
  }
  std::vector<size_t> start(var.dims.size(), 0), count(var.dims.size(), 1);
  for (size_t k = 0; k < extra.size(); ++k) {
    const DimInfo& d = dims[static_cast<size_t>(extra[k])];
    const long i = k < spec.index.size() ? spec.index[k] : 0;
    if (d.len == 0) throw InputError(where + ": dimension '" + d.name + "' is empty; there is no data to read");
    if (i < 0 || static_cast<size_t>(i) >= d.len)
      throw InputError(where + ": index " + std::to_string(i) + " for dimension '" + d.name + "' is out of range; valid: 0.." +
                       std::to_string(d.len - 1));
    start[static_cast<size_t>(extra[k])] = static_cast<size_t>(i);
  }

  const size_t nlat = dims[static_cast<size_t>(lat_pos)].len, nlon = dims[static_cast<size_t>(lon_pos)].len;
  if (nlat < 2) throw InputError(where + ": latitude dimension has " + std::to_string(nlat) + " value(s); at least 2 are needed");
  if (nlon < 2) throw InputError(where + ": longitude dimension has " + std::to_string(nlon) + " value(s); at least 2 are needed");
  if (nlat > kMaxCells / nlon)
    throw InputError(where + ": a " + std::to_string(nlat) + " x " + std::to_string(nlon) + " slice is too large (limit " +
                     std::to_string(kMaxCells) + " cells); coarsen the data first");
  // netCDF-3 stores the slice uncompressed, so a header promising more than the file holds is corrupt.
  int format = 0;
  size_t type_size = 0;
  f.check(nc_inq_format(f.id(), &format), "reading the format");
  f.check(nc_inq_type(f.id(), var.type, nullptr, &type_size), "reading the variable type");
  if (format == NC_FORMAT_CLASSIC || format == NC_FORMAT_64BIT_OFFSET || format == NC_FORMAT_CDF5) {
    std::error_code ec;
    const auto fsize = std::filesystem::file_size(f.path(), ec);
    const uint64_t need = std::max<uint64_t>(nlat * nlon * type_size, classic_min_bytes(f, format));
    if (!ec && need > fsize)
      throw InputError("'" + f.path() + "': the header describes at least " + std::to_string(need) +
                       " bytes but the file has " + std::to_string(fsize) + "; the file is truncated, copy it again");
  }

  // Coordinates, normalised.
  std::vector<double> lat_raw = read_coord(f, lat_var, nlat);
  const std::string lat_where = "latitude coordinate '" + lat_var.name + "' in '" + f.path() + "'";
  const std::vector<size_t> lat_order = ascending_order(lat_raw, lat_where);
  LatLonGrid g;
  g.lat.resize(nlat);
  for (size_t i = 0; i < nlat; ++i) {
    double la = lat_raw[lat_order[i]];
    if (la < -90.0 - 1e-6 || la > 90.0 + 1e-6)
      throw InputError(lat_where + " has the value " + fmt(la) + ", outside [-90, 90]; is it really latitude?");
    g.lat[i] = std::clamp(la, -90.0, 90.0);
  }
  const bool lat_descending = lat_order.front() != 0;
  LonLayout lon = arrange_lon(read_coord(f, lon_var, nlon), "longitude coordinate '" + lon_var.name + "' in '" + f.path() + "'");
  g.lon = lon.lon;
  g.global_lon = lon.global;
  g.path = f.path();
  g.variable = var.name;
  g.units = text_att(f, var.id, "units").value_or("");
  g.long_name = text_att(f, var.id, "long_name").value_or("");

  const NumAtt scale_att = num_att(f, var.id, "scale_factor");
  const NumAtt offset_att = num_att(f, var.id, "add_offset");
  const double scale = scale_att.values.empty() ? 1.0 : scale_att.values[0];
  const double offset = offset_att.values.empty() ? 0.0 : offset_att.values[0];
  const MissingRule rule = missing_rule(f, var);

  // Read blocks of source rows; the staging buffer's layout follows the order of lat/lon in the file.
  const size_t rows = nlat, cols = g.lon.size();
  g.data.assign(rows * cols, 0.0f);
  const size_t block = std::max<size_t>(1, kBlockValues / nlon);
  std::vector<double> buf;
  size_t missing = 0;
  const bool lat_first = lat_pos < lon_pos;
  for (size_t r0 = 0; r0 < nlat; r0 += block) {
    const size_t k = std::min(block, nlat - r0);
    start[static_cast<size_t>(lat_pos)] = r0;
    count[static_cast<size_t>(lat_pos)] = k;
    start[static_cast<size_t>(lon_pos)] = 0;
    count[static_cast<size_t>(lon_pos)] = nlon;
    buf.resize(k * nlon);
    f.check(nc_get_vara_double(f.id(), var.id, start.data(), count.data(), buf.data()),
            "reading " + where + " rows " + std::to_string(r0) + ".." + std::to_string(r0 + k - 1));
    for (size_t i = 0; i < k; ++i) {
      const size_t src_row = r0 + i;
      const size_t dst_row = lat_descending ? nlat - 1 - src_row : src_row;
      float* out = &g.data[dst_row * cols];
      for (size_t c = 0; c < cols; ++c) {
        const size_t sc = lon.src[c];
        const double raw = lat_first ? buf[i * nlon + sc] : buf[sc * k + i];
        float value = NAN;
        if (!rule.raw_missing(raw)) {
          const double u = raw * scale + offset;
          if (!rule.unpacked_missing(u)) value = static_cast<float>(u);
        }
        if (!std::isfinite(value)) value = NAN, ++missing;
        out[c] = value;
      }
    }
  }

  finish_grid(g, missing, policy, where, extra.empty() ? "" : "; try another index for the non-lat/lon dimensions");
  return g;
}

}  // namespace lodglobe
