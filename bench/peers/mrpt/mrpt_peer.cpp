// radhar-mrpt-peer: the peer benchmark of radhar's collision query against MRPT's
// lookup-table PTG, mrpt::nav::CPTG_DiffDrive_C (circular arcs, a subclass of
// CPTG_DiffDrive_CollisionGridBased).
//
// One "query" is what MRPT's reactive navigator does per tick for one PTG:
// initTPObstacles() and then updateTPObstacle() for every obstacle point, here for
// every PTG of the family (forward K=+1 and backward K=-1 by default). It is timed
// with std::chrono::steady_clock, one warm-up then --repeats runs, and printed as ONE
// JSON object on stdout. Errors go to stderr, with exit status 2 (usage) or 1 (other).
//
// Each scene also reports "lookup_only_us": the same table walk without MRPT's
// per-entry post-processing (internal_TPObsDistancePostprocess, which tests whether
// the obstacle lies inside the footprint for COLLISION_BEHAVIOR). It is not MRPT's
// API; it shows how much of query_us is the look-up itself. "lookup_only_differs"
// counts paths where the two disagree (0 unless obstacles lie inside the footprint).
//
// Units: metres, seconds, rad/s. Robot frame: x forward, y left, origin at the point
// that follows the path (MRPT's PTG origin).

#include <mrpt/config/CConfigFileMemory.h>
#include <mrpt/math/CPolygon.h>
#include <mrpt/nav/tpspace/CPTG_DiffDrive_C.h>
#include <mrpt/version.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace
{
constexpr const char* kUsage = R"(usage: radhar-mrpt-peer --footprint FOOTPRINT.json --paths N --cache-dir DIR
                        --scene NAME=POINTS.csv [--scene ...] [options]

Times MRPT's CPTG_DiffDrive_C collision look-up (initTPObstacles + updateTPObstacle
for every obstacle point) and prints one JSON object on stdout.

required:
  --footprint FILE     {"polygon": [[x, y], ...]} robot frame [m]
  --paths N            total number of paths (alpha values) over all PTGs
  --cache-dir DIR      where MRPT's collision-grid cache files live (created if
                       missing); the file name encodes every PTG parameter and a
                       hash of the footprint, so different set-ups never clobber
                       each other
  --scene NAME=CSV     obstacle points, CSV with header "x,y" [m], robot frame;
                       repeatable
options:
  --resolution R       collision-grid cell size [m]            (default 0.02)
  --ref-distance D     path length, MRPT's refDistance [m]     (default 4)
  --v-max V            linear speed of every path [m/s]        (default 1)
  --w-max W            largest turn rate [rad/s]               (default 1)
  --direction DIR      both | forward | backward               (default both)
                       both: two PTGs, K=+1 with ceil(N/2) paths and K=-1 with
                       floor(N/2) paths
  --turning-radius-reference R
                       MRPT's pseudometre weight of rotation [m] (default 0:
                       path distance = arc length of the origin, = v_max * t)
  --repeats K          timed queries per scene after one warm-up (default 30)
  --dump-tp DIR        also write DIR/NAME.csv with every path's free distance
  --help
)";

struct UsageError : std::runtime_error
{
	using std::runtime_error::runtime_error;
};

// ---------------------------------------------------------------- tiny JSON reader
// Enough JSON for the footprint file: objects, arrays, numbers, strings, literals.
struct JValue
{
	enum class Kind
	{
		Null,
		Bool,
		Number,
		String,
		Array,
		Object
	};
	Kind kind{Kind::Null};
	double number{0};
	bool boolean{false};
	std::string str;
	std::vector<JValue> items;
	std::vector<std::pair<std::string, JValue>> members;
};

class JParser
{
   public:
	explicit JParser(std::string text) : s_(std::move(text)) {}

	JValue parseDocument()
	{
		JValue v = parseValue();
		skipWs();
		if (i_ != s_.size()) fail("trailing characters after the JSON value");
		return v;
	}

   private:
	std::string s_;
	size_t i_{0};

	[[noreturn]] void fail(const std::string& what) const
	{
		throw std::runtime_error(
			"invalid JSON at offset " + std::to_string(i_) + ": " + what);
	}
	void skipWs()
	{
		while (i_ < s_.size() &&
			   (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' ||
				s_[i_] == '\r'))
			++i_;
	}
	bool eat(char c)
	{
		skipWs();
		if (i_ < s_.size() && s_[i_] == c)
		{
			++i_;
			return true;
		}
		return false;
	}
	void expect(char c)
	{
		if (!eat(c)) fail(std::string("expected '") + c + "'");
	}
	std::string parseString()
	{
		expect('"');
		std::string out;
		while (i_ < s_.size() && s_[i_] != '"')
		{
			char c = s_[i_++];
			if (c == '\\')
			{
				if (i_ >= s_.size()) fail("unterminated escape");
				const char e = s_[i_++];
				switch (e)
				{
					case 'n': out += '\n'; break;
					case 't': out += '\t'; break;
					case 'r': out += '\r'; break;
					case 'b': out += '\b'; break;
					case 'f': out += '\f'; break;
					case 'u':
						// Keys we need are ASCII; keep the escape verbatim.
						out += "\\u";
						break;
					default: out += e;
				}
			}
			else
				out += c;
		}
		if (i_ >= s_.size()) fail("unterminated string");
		++i_;
		return out;
	}
	JValue parseValue()
	{
		skipWs();
		if (i_ >= s_.size()) fail("unexpected end of input");
		JValue v;
		const char c = s_[i_];
		if (c == '{')
		{
			++i_;
			v.kind = JValue::Kind::Object;
			if (eat('}')) return v;
			do
			{
				skipWs();
				std::string key = parseString();
				expect(':');
				v.members.emplace_back(std::move(key), parseValue());
			} while (eat(','));
			expect('}');
		}
		else if (c == '[')
		{
			++i_;
			v.kind = JValue::Kind::Array;
			if (eat(']')) return v;
			do
				v.items.push_back(parseValue());
			while (eat(','));
			expect(']');
		}
		else if (c == '"')
		{
			v.kind = JValue::Kind::String;
			v.str = parseString();
		}
		else if (s_.compare(i_, 4, "true") == 0)
		{
			i_ += 4;
			v.kind = JValue::Kind::Bool;
			v.boolean = true;
		}
		else if (s_.compare(i_, 5, "false") == 0)
		{
			i_ += 5;
			v.kind = JValue::Kind::Bool;
		}
		else if (s_.compare(i_, 4, "null") == 0)
			i_ += 4;
		else
		{
			const char* begin = s_.c_str() + i_;
			char* end = nullptr;
			errno = 0;
			const double x = std::strtod(begin, &end);
			if (end == begin || errno == ERANGE) fail("expected a value");
			i_ += static_cast<size_t>(end - begin);
			v.kind = JValue::Kind::Number;
			v.number = x;
		}
		return v;
	}
};

std::string readFile(const fs::path& p)
{
	std::ifstream f(p, std::ios::binary);
	if (!f) throw std::runtime_error(p.string() + ": cannot open: " + std::strerror(errno));
	std::ostringstream ss;
	ss << f.rdbuf();
	return ss.str();
}

std::vector<std::pair<double, double>> readFootprint(const fs::path& p)
{
	JValue doc;
	try
	{
		doc = JParser(readFile(p)).parseDocument();
	}
	catch (const std::exception& e)
	{
		throw std::runtime_error(p.string() + ": " + e.what());
	}
	if (doc.kind != JValue::Kind::Object)
		throw std::runtime_error(p.string() + ": expected a JSON object {\"polygon\": [[x, y], ...]}");
	const JValue* poly = nullptr;
	for (const auto& [k, v] : doc.members)
		if (k == "polygon") poly = &v;
	if (!poly || poly->kind != JValue::Kind::Array)
		throw std::runtime_error(p.string() + ": missing \"polygon\": [[x, y], ...]");
	std::vector<std::pair<double, double>> out;
	for (size_t i = 0; i < poly->items.size(); i++)
	{
		const JValue& v = poly->items[i];
		if (v.kind != JValue::Kind::Array || v.items.size() != 2 ||
			v.items[0].kind != JValue::Kind::Number ||
			v.items[1].kind != JValue::Kind::Number)
			throw std::runtime_error(
				p.string() + ": polygon[" + std::to_string(i) + "] must be [x, y] (two numbers)");
		const double x = v.items[0].number, y = v.items[1].number;
		if (!std::isfinite(x) || !std::isfinite(y))
			throw std::runtime_error(p.string() + ": polygon[" + std::to_string(i) + "] is not finite");
		out.emplace_back(x, y);
	}
	if (out.size() < 3)
		throw std::runtime_error(p.string() + ": the polygon needs at least 3 vertices");
	return out;
}

// ---------------------------------------------------------------- CSV points
std::string trim(const std::string& s)
{
	const auto b = s.find_first_not_of(" \t\r\n");
	if (b == std::string::npos) return {};
	const auto e = s.find_last_not_of(" \t\r\n");
	return s.substr(b, e - b + 1);
}

bool parseDouble(const std::string& s, double& out)
{
	const std::string t = trim(s);
	if (t.empty()) return false;
	char* end = nullptr;
	errno = 0;
	out = std::strtod(t.c_str(), &end);
	return end == t.c_str() + t.size() && errno != ERANGE && std::isfinite(out);
}

std::vector<std::pair<double, double>> readPoints(const fs::path& p)
{
	std::ifstream f(p);
	if (!f) throw std::runtime_error(p.string() + ": cannot open: " + std::strerror(errno));
	std::string line;
	size_t lineno = 0;
	bool header = false;
	std::vector<std::pair<double, double>> pts;
	while (std::getline(f, line))
	{
		++lineno;
		const std::string t = trim(line);
		if (t.empty()) continue;
		if (!header)
		{
			std::string h;
			for (char c : t)
				if (c != ' ' && c != '\t') h += c;
			if (h.rfind("\xEF\xBB\xBF", 0) == 0) h = h.substr(3);  // UTF-8 BOM
			if (h != "x,y")
				throw std::runtime_error(
					p.string() + ":" + std::to_string(lineno) + ": expected the header \"x,y\", got \"" + t + "\"");
			header = true;
			continue;
		}
		const auto comma = t.find(',');
		double x = 0, y = 0;
		if (comma == std::string::npos || !parseDouble(t.substr(0, comma), x) ||
			!parseDouble(t.substr(comma + 1), y))
			throw std::runtime_error(
				p.string() + ":" + std::to_string(lineno) + ": expected two finite numbers \"x,y\", got \"" + t + "\"");
		pts.emplace_back(x, y);
	}
	if (f.bad()) throw std::runtime_error(p.string() + ": read error");
	if (!header) throw std::runtime_error(p.string() + ": empty file (expected the header \"x,y\")");
	return pts;
}

// ---------------------------------------------------------------- the PTG
/** CPTG_DiffDrive_C with read access to its protected collision grid, to count the
 * table. Adds no state and no behaviour: serialization, getDescription() and the
 * cache file are those of CPTG_DiffDrive_C. */
class PeerPTG : public mrpt::nav::CPTG_DiffDrive_C
{
   public:
	struct TableStats
	{
		size_t cells{0}, entries{0}, bytes{0};
		size_t size_x{0}, size_y{0};
		double x_min{0}, x_max{0}, y_min{0}, y_max{0};
	};
	TableStats tableStats() const
	{
		TableStats s;
		const auto& g = m_collisionGrid;
		s.size_x = g.getSizeX();
		s.size_y = g.getSizeY();
		s.x_min = g.getXMin();
		s.x_max = g.getXMax();
		s.y_min = g.getYMin();
		s.y_max = g.getYMax();
		for (const auto& cell : g.data())
		{
			++s.cells;
			s.entries += cell.size();
		}
		// Payload the query reads: one std::vector header per cell plus its
		// (k: uint16, distance: float) pairs (size(), not capacity()).
		s.bytes = s.cells * sizeof(TCollisionCell) +
			s.entries * sizeof(TCollisionCell::value_type);
		return s;
	}
	/** The bare table walk of updateTPObstacle(), without MRPT's per-entry
	 * post-processing (internal_TPObsDistancePostprocess: the point-in-footprint test
	 * for COLLISION_BEHAVIOR). Not MRPT's API; timed only to show where its time
	 * goes. Same result as updateTPObstacle() for obstacles outside the footprint. */
	void lookupOnly(double ox, double oy, std::vector<double>& tp) const
	{
		for (const auto& [k, d] : m_collisionGrid.getTPObstacle(ox, oy))
			if (d < tp[k]) tp[k] = d;
	}
};

struct PtgSetup
{
	int K{1};
	unsigned paths{0};
	std::unique_ptr<PeerPTG> ptg;
	fs::path cache;
	bool cached{false};
	double build_s{0}, load_s{0};
	uintmax_t cache_bytes{0};
	PeerPTG::TableStats stats;
};

std::string fmtNum(double x)
{
	char buf[64];
	std::snprintf(buf, sizeof buf, "%.17g", x);
	return buf;
}

std::string shortNum(double x)
{
	char buf[64];
	std::snprintf(buf, sizeof buf, "%g", x);
	return buf;
}

uint64_t fnv1a(const std::string& s)
{
	uint64_t h = 1469598103934665603ull;
	for (unsigned char c : s)
	{
		h ^= c;
		h *= 1099511628211ull;
	}
	return h;
}

std::string jsonString(const std::string& s)
{
	std::string out = "\"";
	for (unsigned char c : s)
	{
		switch (c)
		{
			case '"': out += "\\\""; break;
			case '\\': out += "\\\\"; break;
			case '\n': out += "\\n"; break;
			case '\r': out += "\\r"; break;
			case '\t': out += "\\t"; break;
			default:
				if (c < 0x20)
				{
					char buf[8];
					std::snprintf(buf, sizeof buf, "\\u%04x", c);
					out += buf;
				}
				else
					out += static_cast<char>(c);
		}
	}
	return out + "\"";
}

struct Scene
{
	std::string name;
	fs::path csv;
	std::vector<std::pair<double, double>> pts;
};

struct Args
{
	fs::path footprint, cache_dir, dump_dir;
	long paths{-1};
	double resolution{0.02}, ref_distance{4.0}, v_max{1.0}, w_max{1.0};
	double turning_radius_reference{0.0};
	std::string direction{"both"};
	long repeats{30};
	std::vector<Scene> scenes;
};

double argDouble(const std::string& flag, const std::string& v)
{
	double x = 0;
	if (!parseDouble(v, x)) throw UsageError(flag + ": expected a number, got \"" + v + "\"");
	return x;
}

long argLong(const std::string& flag, const std::string& v)
{
	char* end = nullptr;
	errno = 0;
	const long x = std::strtol(v.c_str(), &end, 10);
	if (v.empty() || *end != '\0' || errno == ERANGE)
		throw UsageError(flag + ": expected an integer, got \"" + v + "\"");
	return x;
}

Args parseArgs(int argc, char** argv)
{
	Args a;
	for (int i = 1; i < argc; i++)
	{
		std::string flag = argv[i];
		std::string val;
		bool has_inline = false;
		if (flag == "--help" || flag == "-h")
		{
			std::cout << kUsage;
			std::exit(0);
		}
		if (const auto eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos)
		{
			val = flag.substr(eq + 1);
			flag = flag.substr(0, eq);
			has_inline = true;
		}
		auto next = [&]() -> std::string {
			if (has_inline) return val;
			if (i + 1 >= argc) throw UsageError(flag + ": missing value");
			return argv[++i];
		};
		if (flag == "--footprint") a.footprint = next();
		else if (flag == "--paths") a.paths = argLong(flag, next());
		else if (flag == "--cache-dir") a.cache_dir = next();
		else if (flag == "--resolution") a.resolution = argDouble(flag, next());
		else if (flag == "--ref-distance") a.ref_distance = argDouble(flag, next());
		else if (flag == "--v-max") a.v_max = argDouble(flag, next());
		else if (flag == "--w-max") a.w_max = argDouble(flag, next());
		else if (flag == "--turning-radius-reference")
			a.turning_radius_reference = argDouble(flag, next());
		else if (flag == "--direction") a.direction = next();
		else if (flag == "--repeats") a.repeats = argLong(flag, next());
		else if (flag == "--dump-tp") a.dump_dir = next();
		else if (flag == "--scene")
		{
			const std::string s = next();
			const auto eq = s.find('=');
			if (eq == std::string::npos || eq == 0 || eq + 1 == s.size())
				throw UsageError("--scene: expected NAME=POINTS.csv, got \"" + s + "\"");
			Scene sc;
			sc.name = s.substr(0, eq);
			sc.csv = s.substr(eq + 1);
			for (const auto& o : a.scenes)
				if (o.name == sc.name) throw UsageError("--scene: duplicate name \"" + sc.name + "\"");
			a.scenes.push_back(std::move(sc));
		}
		else
			throw UsageError("unknown argument \"" + std::string(argv[i]) + "\"");
	}
	if (a.footprint.empty()) throw UsageError("--footprint is required");
	if (a.cache_dir.empty()) throw UsageError("--cache-dir is required");
	if (a.scenes.empty()) throw UsageError("give at least one --scene NAME=POINTS.csv");
	if (a.direction != "both" && a.direction != "forward" && a.direction != "backward")
		throw UsageError("--direction must be both, forward or backward, got \"" + a.direction + "\"");
	const long min_paths = a.direction == "both" ? 2 : 1;
	if (a.paths < min_paths || a.paths > (a.direction == "both" ? 2 * 65535L : 65535L))
		throw UsageError("--paths must be given, >= " + std::to_string(min_paths) + " and fit MRPT's 16-bit path index");
	if (!(a.resolution > 0)) throw UsageError("--resolution must be > 0");
	if (!(a.ref_distance > 0)) throw UsageError("--ref-distance must be > 0");
	if (!(a.v_max > 0)) throw UsageError("--v-max must be > 0");
	if (!(a.w_max > 0)) throw UsageError("--w-max must be > 0");
	if (!(a.turning_radius_reference >= 0))
		throw UsageError("--turning-radius-reference must be >= 0");
	if (a.repeats < 1) throw UsageError("--repeats must be >= 1");
	return a;
}

void setupPtg(const Args& a, const std::vector<std::pair<double, double>>& poly, PtgSetup& s)
{
	const std::string sec = "PTG";
	mrpt::config::CConfigFileMemory cfg;
	cfg.write(sec, "num_paths", static_cast<int>(s.paths));
	cfg.write(sec, "refDistance", a.ref_distance);
	cfg.write(sec, "resolution", a.resolution);
	cfg.write(sec, "v_max_mps", a.v_max);
	cfg.write(sec, "w_max_dps", a.w_max * 180.0 / M_PI);
	cfg.write(sec, "turningRadiusReference", a.turning_radius_reference);
	cfg.write(sec, "K", s.K);
	for (size_t i = 0; i < poly.size(); i++)
	{
		cfg.write(sec, "shape_x" + std::to_string(i), poly[i].first);
		cfg.write(sec, "shape_y" + std::to_string(i), poly[i].second);
	}
	s.ptg = std::make_unique<PeerPTG>();
	s.ptg->loadFromConfigFile(cfg, sec);

	// The cache file name encodes every parameter that shapes the table. MRPT itself
	// also checks shape, description, path count, speeds and grid, and rebuilds (and
	// overwrites) a file that does not match.
	std::string fp_key;
	for (const auto& [x, y] : poly) fp_key += fmtNum(x) + "," + fmtNum(y) + ";";
	char hash[32];
	std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(fnv1a(fp_key)));
	const std::string name = std::string("mrpt-") + MRPT_version_str + "-C_K" + (s.K > 0 ? "+1" : "-1") +
		"-n" + std::to_string(s.paths) + "-r" + shortNum(a.resolution) + "-D" + shortNum(a.ref_distance) +
		"-v" + shortNum(a.v_max) + "-w" + shortNum(a.w_max) + "-trr" + shortNum(a.turning_radius_reference) +
		"-fp" + hash + ".colgrid";
	std::string clean;
	for (char c : name) clean += (c == ' ') ? '_' : c;
	s.cache = a.cache_dir / clean;

	std::error_code ec;
	const bool existed = fs::exists(s.cache, ec);
	fs::file_time_type mtime_before{};
	uintmax_t size_before = 0;
	if (existed)
	{
		mtime_before = fs::last_write_time(s.cache, ec);
		size_before = fs::file_size(s.cache, ec);
	}

	// stdout carries only the JSON result: anything MRPT prints goes to stderr.
	std::streambuf* const cout_buf = std::cout.rdbuf(std::cerr.rdbuf());
	const auto t0 = std::chrono::steady_clock::now();
	try
	{
		s.ptg->initialize(s.cache.string(), /*verbose=*/false);
	}
	catch (...)
	{
		std::cout.rdbuf(cout_buf);
		throw;
	}
	const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
	std::cout.rdbuf(cout_buf);

	// MRPT writes the file only after building the grid, so an unchanged file means
	// that it was loaded.
	bool unchanged = false;
	if (existed && fs::exists(s.cache, ec))
		unchanged = fs::last_write_time(s.cache, ec) == mtime_before &&
			fs::file_size(s.cache, ec) == size_before;
	s.cached = existed && unchanged;
	if (s.cached)
		s.load_s = dt;
	else
		s.build_s = dt;
	s.cache_bytes = fs::exists(s.cache, ec) ? fs::file_size(s.cache, ec) : 0;
	s.stats = s.ptg->tableStats();
}

struct Timing
{
	double min{0}, median{0}, max{0};
};

Timing summarize(std::vector<double> us)
{
	std::sort(us.begin(), us.end());
	Timing t;
	t.min = us.front();
	t.max = us.back();
	const size_t n = us.size();
	t.median = n % 2 ? us[n / 2] : 0.5 * (us[n / 2 - 1] + us[n / 2]);
	return t;
}

int run(int argc, char** argv)
{
	const Args a = parseArgs(argc, argv);
	const auto poly = readFootprint(a.footprint);
	std::vector<Scene> scenes = a.scenes;
	for (auto& sc : scenes) sc.pts = readPoints(sc.csv);

	std::error_code ec;
	fs::create_directories(a.cache_dir, ec);
	if (ec) throw std::runtime_error(a.cache_dir.string() + ": cannot create: " + ec.message());
	if (!a.dump_dir.empty())
	{
		fs::create_directories(a.dump_dir, ec);
		if (ec) throw std::runtime_error(a.dump_dir.string() + ": cannot create: " + ec.message());
	}

	std::vector<PtgSetup> ptgs;
	const unsigned N = static_cast<unsigned>(a.paths);
	if (a.direction == "both")
	{
		ptgs.resize(2);
		ptgs[0].K = +1;
		ptgs[0].paths = (N + 1) / 2;
		ptgs[1].K = -1;
		ptgs[1].paths = N / 2;
	}
	else
	{
		ptgs.resize(1);
		ptgs[0].K = a.direction == "forward" ? +1 : -1;
		ptgs[0].paths = N;
	}
	for (auto& s : ptgs) setupPtg(a, poly, s);

	// TP-obstacle arrays, one per PTG, reused by every query.
	std::vector<std::vector<double>> tp(ptgs.size());
	auto query = [&](const std::vector<std::pair<double, double>>& pts) {
		for (size_t j = 0; j < ptgs.size(); j++)
		{
			const PeerPTG& g = *ptgs[j].ptg;
			std::vector<double>& t = tp[j];
			g.initTPObstacles(t);
			for (const auto& [ox, oy] : pts) g.updateTPObstacle(ox, oy, t);
		}
	};
	std::vector<std::vector<double>> tp_raw(ptgs.size());
	auto queryRaw = [&](const std::vector<std::pair<double, double>>& pts) {
		for (size_t j = 0; j < ptgs.size(); j++)
		{
			const PeerPTG& g = *ptgs[j].ptg;
			std::vector<double>& t = tp_raw[j];
			g.initTPObstacles(t);
			for (const auto& [ox, oy] : pts) g.lookupOnly(ox, oy, t);
		}
	};
	auto timeIt = [&](auto&& fn, const std::vector<std::pair<double, double>>& pts) {
		fn(pts);  // warm-up
		std::vector<double> us;
		us.reserve(static_cast<size_t>(a.repeats));
		for (long r = 0; r < a.repeats; r++)
		{
			const auto t0 = std::chrono::steady_clock::now();
			fn(pts);
			const auto t1 = std::chrono::steady_clock::now();
			us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
		}
		return summarize(us);
	};

	std::ostringstream js;
	js << "{\"peer\": \"mrpt\", \"mrpt_version\": " << jsonString(std::string(MRPT_version_str).substr(5))
	   << ", \"ptg_class\": \"CPTG_DiffDrive_C\", \"paths\": " << N
	   << ", \"resolution\": " << fmtNum(a.resolution) << ", \"ref_distance\": " << fmtNum(a.ref_distance)
	   << ", \"v_max\": " << fmtNum(a.v_max) << ", \"w_max\": " << fmtNum(a.w_max)
	   << ", \"turning_radius_reference\": " << fmtNum(a.turning_radius_reference)
	   << ", \"direction\": " << jsonString(a.direction);
	double build_s = 0, load_s = 0;
	bool all_cached = true;
	uintmax_t table_bytes = 0, cache_bytes = 0;
	for (const auto& s : ptgs)
	{
		build_s += s.build_s;
		load_s += s.load_s;
		all_cached = all_cached && s.cached;
		table_bytes += s.stats.bytes;
		cache_bytes += s.cache_bytes;
	}
	js << ", \"build_s\": " << fmtNum(build_s) << ", \"load_s\": " << fmtNum(load_s)
	   << ", \"cached\": " << (all_cached ? "true" : "false") << ", \"table_bytes\": " << table_bytes
	   << ", \"table_bytes_means\": \"in-memory payload: per grid cell one std::vector header ("
	   << sizeof(std::vector<std::pair<uint16_t, float>>) << " B) + 8 B per (k, distance) entry\""
	   << ", \"cache_bytes\": " << cache_bytes << ", \"collision_behavior\": "
	   << (mrpt::nav::CParameterizedTrajectoryGenerator::COLLISION_BEHAVIOR() == mrpt::nav::COLL_BEH_BACK_AWAY
			   ? "\"COLL_BEH_BACK_AWAY\""
			   : "\"COLL_BEH_STOP\"")
	   << ", \"repeats\": " << a.repeats << ", \"ptgs\": [";
	for (size_t j = 0; j < ptgs.size(); j++)
	{
		const auto& s = ptgs[j];
		const auto& st = s.stats;
		js << (j ? ", " : "") << "{\"K\": " << s.K << ", \"description\": " << jsonString(s.ptg->getDescription())
		   << ", \"paths\": " << s.paths << ", \"cache_file\": " << jsonString(fs::absolute(s.cache).string())
		   << ", \"cached\": " << (s.cached ? "true" : "false") << ", \"build_s\": " << fmtNum(s.build_s)
		   << ", \"load_s\": " << fmtNum(s.load_s) << ", \"cache_bytes\": " << s.cache_bytes
		   << ", \"table_bytes\": " << st.bytes << ", \"table_entries\": " << st.entries
		   << ", \"grid\": {\"size_x\": " << st.size_x << ", \"size_y\": " << st.size_y
		   << ", \"x_min\": " << fmtNum(st.x_min) << ", \"x_max\": " << fmtNum(st.x_max)
		   << ", \"y_min\": " << fmtNum(st.y_min) << ", \"y_max\": " << fmtNum(st.y_max) << "}"
		   << ", \"max_steps\": " << s.ptg->getPathStepCount(0) << "}";
	}
	js << "], \"scenes\": [";

	for (size_t si = 0; si < scenes.size(); si++)
	{
		const Scene& sc = scenes[si];
		const Timing traw = timeIt(queryRaw, sc.pts);
		const Timing t = timeIt(query, sc.pts);
		size_t raw_differs = 0;
		for (size_t j = 0; j < ptgs.size(); j++)
			for (size_t k = 0; k < tp[j].size(); k++)
				if (tp[j][k] != tp_raw[j][k]) ++raw_differs;
		size_t blocked = 0;
		double min_free = a.ref_distance;
		for (size_t j = 0; j < ptgs.size(); j++)
			for (double d : tp[j])
			{
				if (d < ptgs[j].ptg->getRefDistance()) ++blocked;
				min_free = std::min(min_free, d);
			}
		if (!a.dump_dir.empty())
		{
			const fs::path out = a.dump_dir / (sc.name + ".csv");
			std::ofstream f(out);
			if (!f) throw std::runtime_error(out.string() + ": cannot write");
			f << "K,k,v,omega,free_m,free_s\n";
			for (size_t j = 0; j < ptgs.size(); j++)
			{
				const auto& g = *ptgs[j].ptg;
				for (uint16_t k = 0; k < g.getPathCount(); k++)
				{
					// MRPT's C-PTG: v = V_MAX sign(K), w = alpha/pi W_MAX sign(K).
					const double v = a.v_max * ptgs[j].K;
					const double w = g.index2alpha(k) / M_PI * a.w_max * ptgs[j].K;
					f << ptgs[j].K << "," << k << "," << fmtNum(v) << "," << fmtNum(w) << ","
					  << fmtNum(tp[j][k]) << "," << fmtNum(tp[j][k] / a.v_max) << "\n";
				}
			}
		}
		js << (si ? ", " : "") << "{\"name\": " << jsonString(sc.name) << ", \"points\": " << sc.pts.size()
		   << ", \"query_us\": {\"min\": " << fmtNum(t.min) << ", \"median\": " << fmtNum(t.median)
		   << ", \"max\": " << fmtNum(t.max) << "}, \"lookup_only_us\": {\"min\": " << fmtNum(traw.min)
		   << ", \"median\": " << fmtNum(traw.median) << ", \"max\": " << fmtNum(traw.max)
		   << "}, \"lookup_only_differs\": " << raw_differs << ", \"blocked_paths\": " << blocked
		   << ", \"min_free_m\": " << fmtNum(min_free) << "}";
	}
	js << "]}";
	std::cout << js.str() << std::endl;
	return 0;
}
}  // namespace

int main(int argc, char** argv)
{
	try
	{
		return run(argc, argv);
	}
	catch (const UsageError& e)
	{
		std::cerr << "radhar-mrpt-peer: " << e.what() << "\n(see radhar-mrpt-peer --help)\n";
		return 2;
	}
	catch (const std::exception& e)
	{
		std::cerr << "radhar-mrpt-peer: " << e.what() << "\n";
		return 1;
	}
}
