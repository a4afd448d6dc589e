// kr210ctl plot: joint curves of a run against the robot's limits, the following error and the
// loop's wake-up latency, drawn by gnuplot (Debian gnuplot-nox). A file of several runs
// (pick-place --all) gets a dotted line where each run starts and each run's result on the phase
// panel; a stepped run (no wake-ups, every latency 0) gets no latency panel. The data handed to
// gnuplot is written as plain .dat files beside a plot.gp script, so a test (or a person) can check
// exactly what is drawn, and re-run or tweak the plot without kr210ctl.
#include "../plot/telemetry_csv.hpp"
#include "../plot/telemetry_runs.hpp"
#include "command.hpp"
#include "kr210/config/robot.hpp"
#include "kr210/control/phase.hpp"
#include "numbers.hpp"
#include "telemetry_input.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace kr210::cli {
namespace {

namespace fs = std::filesystem;

struct PlotOptions {
  std::string telemetry;
  std::string output;  // .png or .svg
  std::string data_dir;
  std::string config;
  std::vector<int> joints;
  int buckets = 2000;  // curve points kept per joint: each bucket keeps its extremes
  bool render = true;
};

/// d(values)/dt by a central difference over +-half samples (one-sided at the ends).
std::vector<double> derivative(const std::vector<double>& t, const std::vector<double>& values,
                               std::size_t half) {
  const std::size_t n = t.size();
  std::vector<double> out(n, 0.0);
  if (n < 2)
    return out;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i >= half ? i - half : 0;
    const std::size_t b = std::min(n - 1, i + half);
    const double dt = t[b] - t[a];
    out[i] = dt > 0.0 ? (values[b] - values[a]) / dt : 0.0;
  }
  return out;
}

/// Rows to keep so that a curve of `buckets` points still shows every peak: the rows are cut into
/// buckets and each bucket keeps its first row and, for every column, the rows of its minimum and
/// maximum. The plotted extremes are therefore the data's extremes.
std::vector<std::size_t> envelope_rows(const std::vector<const std::vector<double>*>& columns,
                                       std::size_t rows, std::size_t buckets) {
  std::vector<std::size_t> keep;
  if (rows <= 2 * buckets) {
    keep.resize(rows);
    for (std::size_t i = 0; i < rows; ++i)
      keep[i] = i;
    return keep;
  }
  const double per_bucket = static_cast<double>(rows) / static_cast<double>(buckets);
  std::set<std::size_t> picked;
  for (std::size_t b = 0; b < buckets; ++b) {
    const auto begin = static_cast<std::size_t>(std::floor(static_cast<double>(b) * per_bucket));
    const auto end = std::min(
        rows, static_cast<std::size_t>(std::floor(static_cast<double>(b + 1) * per_bucket)));
    if (begin >= end)
      continue;
    picked.clear();
    picked.insert(begin);
    for (const auto* column : columns) {
      const auto first = column->begin() + static_cast<std::ptrdiff_t>(begin);
      const auto last = column->begin() + static_cast<std::ptrdiff_t>(end);
      const auto [lo, hi] = std::minmax_element(first, last);
      picked.insert(static_cast<std::size_t>(lo - column->begin()));
      picked.insert(static_cast<std::size_t>(hi - column->begin()));
    }
    keep.insert(keep.end(), picked.begin(), picked.end());
  }
  if (keep.back() != rows - 1)
    keep.push_back(rows - 1);
  return keep;
}

std::ofstream open_out(const fs::path& path) {
  std::ofstream out(path);
  if (!out)
    throw std::runtime_error(path.string() + ": cannot write (" + std::strerror(errno) + ")");
  return out;
}

/// A string literal for a gnuplot script (single quotes, '' for a quote).
std::string gp_quote(const std::string& text) {
  std::string out = "'";
  for (const char c : text)
    out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

/// A double-quoted gnuplot string: newlines become \\n (gnuplot expands them), quotes escaped.
std::string gp_dquote(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '\n')
      out += "\\n";
    else if (c == '"' || c == '\\')
      out += std::string("\\") + c;
    else
      out += c;
  }
  return out + "\"";
}

std::string num(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", value);
  return buffer;
}

struct Histogram {
  double width = 1.0;
  std::vector<std::pair<double, std::size_t>> bins;  // lower edge, count (non-empty bins only)
  double median = 0.0;
  double p99 = 0.0;
  double max = 0.0;
};

/// A histogram of `values` over [0, max] with about `target_bins` bins of a round width.
Histogram histogram(std::vector<double> values, int target_bins) {
  Histogram h;
  if (values.empty())
    return h;
  std::sort(values.begin(), values.end());
  const auto at = [&](double p) {
    return values[std::min(values.size() - 1, static_cast<std::size_t>(p * values.size()))];
  };
  h.median = at(0.5);
  h.p99 = at(0.99);
  h.max = values.back();
  const double raw = std::max(h.max, 1e-9) / target_bins;
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  // No narrower than 0.1 us: a stepped clock has no wake-up latency at all (every value 0).
  h.width = std::max(0.1, decade * (raw <= decade       ? 1
                                    : raw <= 2 * decade ? 2
                                    : raw <= 5 * decade ? 5
                                                        : 10));
  std::vector<std::size_t> counts(static_cast<std::size_t>(h.max / h.width) + 1, 0);
  for (const double v : values)
    ++counts[std::min(counts.size() - 1, static_cast<std::size_t>(std::max(0.0, v) / h.width))];
  for (std::size_t i = 0; i < counts.size(); ++i)
    if (counts[i] > 0)
      h.bins.emplace_back(static_cast<double>(i) * h.width, counts[i]);
  return h;
}

void write_histogram(const fs::path& path, const Histogram& h, const std::string& unit) {
  auto out = open_out(path);
  out << "# bin_low_" << unit << " bin_high_" << unit << " count\n";
  for (const auto& [low, count] : h.bins)
    out << num(low) << ' ' << num(low + h.width) << ' ' << count << '\n';
}

/// gnuplot tic labels "'idle' 0, 'to_pregrasp' 1, ..." from the phase names of the motion layer.
std::string phase_tics() {
  std::string tics;
  for (int p = 0; p < control::kPhaseCount; ++p)
    tics += (p ? ", " : "") + gp_quote(control::phase_name(static_cast<control::Phase>(p))) + " " +
            std::to_string(p);
  return tics;
}

int run_plot(const PlotOptions& options) {
  const auto table = read_telemetry_input(options.telemetry);
  const auto robot =
      config::load_robot(options.config.empty() ? config::default_robot_path() : options.config);
  const auto& limits = robot.model.limits;

  fs::path output = options.output;
  if (output.empty())
    output = fs::path(options.telemetry).replace_extension(".png");
  const std::string ext = output.extension().string();
  if (ext != ".png" && ext != ".svg")
    throw UsageError("-o " + output.string() + ": the output must end in .png or .svg");
  fs::path data_dir = options.data_dir;
  if (data_dir.empty())
    data_dir = fs::path(output).replace_extension("").string() + "_data";
  fs::create_directories(data_dir);
  data_dir = fs::absolute(data_dir);
  output = fs::absolute(output);

  const auto& t = table.column("t_s");
  const std::size_t rows = table.rows();
  const double dt = telemetry::median_step(t);
  // Measured acceleration is not in the telemetry: differentiate measured velocity over +-5 ms,
  // which smooths the cycle-to-cycle quantisation of the encoder-derived velocity.
  const std::size_t half = dt > 0.0 ? std::max<std::size_t>(1, std::lround(0.005 / dt)) : 1;

  auto limits_out = open_out(data_dir / "limits.dat");
  limits_out << "# joint lower_rad upper_rad velocity_rad_s acceleration_rad_s2\n";
  for (const int j : options.joints) {
    const auto k = static_cast<Eigen::Index>(j - 1);
    limits_out << j << ' ' << num(limits.lower_rad[k]) << ' ' << num(limits.upper_rad[k]) << ' '
               << num(limits.velocity_rad_s[k]) << ' ' << num(limits.acceleration_rad_s2[k])
               << '\n';
    const auto& q_cmd = table.joint("q_cmd", j);
    const auto& q = table.joint("q", j);
    const auto& qd_cmd = table.joint("qd_cmd", j);
    const auto& qd = table.joint("qd", j);
    const auto& qdd_cmd = table.joint("qdd_cmd", j);
    const auto qdd = derivative(t, qd, half);
    const auto& err = table.joint("follow_err", j);
    const std::vector<const std::vector<double>*> columns = {&q_cmd,   &q,   &qd_cmd, &qd,
                                                             &qdd_cmd, &qdd, &err};
    const auto keep = envelope_rows(columns, rows, static_cast<std::size_t>(options.buckets));
    auto out = open_out(data_dir / ("joint_" + std::to_string(j) + ".dat"));
    out << "# joint " << j << " of " << options.telemetry << ": " << keep.size() << " of " << rows
        << " rows (each bucket keeps its extremes)\n"
        << "# t_s q_cmd_rad q_rad qd_cmd_rad_s qd_rad_s qdd_cmd_rad_s2 qdd_rad_s2 "
           "follow_err_rad\n";
    for (const std::size_t i : keep) {
      out << num(t[i]);
      for (const auto* column : columns)
        out << ' ' << num((*column)[i]);
      out << '\n';
    }
  }
  limits_out.close();

  // Phase timeline: one row where the phase changes, and the last row.
  {
    const auto& phase = table.column("phase");
    auto out = open_out(data_dir / "phases.dat");
    out << "# t_s phase_id (steps: the phase holds until the next row)\n";
    for (std::size_t i = 0; i < rows; ++i)
      if (i == 0 || i + 1 == rows || phase[i] != phase[i - 1])
        out << num(t[i]) << ' ' << num(phase[i]) << '\n';
  }
  const auto latency = histogram(table.column("wakeup_latency_us"), 60);
  write_histogram(data_dir / "latency.dat", latency, "us");
  const auto compute = histogram(table.column("compute_us"), 60);
  write_histogram(data_dir / "compute.dat", compute, "us");
  std::size_t overruns = 0;
  for (const double v : table.column("overrun"))
    overruns += v != 0.0 ? 1 : 0;
  // A stepped clock runs cycles back to back: no wake-ups, so no latency worth a panel.
  const auto& wakeups = table.column("wakeup_latency_us");
  const bool stepped =
      std::all_of(wakeups.begin(), wakeups.end(), [](double v) { return v == 0.0; });
  const auto runs = telemetry::runs_of(table, options.telemetry);
  {
    auto out = open_out(data_dir / "runs.dat");
    out << "# run t_start_s t_end_s run_result (0 placed, 1 failed, 2 refused, 3 not measured)\n";
    for (const auto& r : runs)
      out << r.run << ' ' << num(r.t_start_s) << ' ' << num(r.t_end_s) << ' '
          << static_cast<int>(r.result) << '\n';
  }

  // The gnuplot script: a grid of panels, one row per joint (position, velocity, acceleration,
  // following error), and a last row with the phase timeline and the two histograms.
  const int n = static_cast<int>(options.joints.size());
  const int width_px = 1800;
  const int row_px = 250;
  const int height_px = row_px * (n + 1) + 40;
  const double row_h = (1.0 - 40.0 / height_px) / (n + 1);
  const fs::path script = data_dir / "plot.gp";
  {
    auto gp = open_out(script);
    gp << "# kr210ctl plot: re-run with `gnuplot " << script.string() << "`\n"
       << "set encoding utf8\n";
    if (ext == ".svg")
      gp << "set terminal svg size " << width_px << ',' << height_px
         << " font 'sans,10' background '#ffffff'\n";
    else
      gp << "set terminal pngcairo size " << width_px << ',' << height_px
         << " font 'sans,9' background '#ffffff'\n";
    gp << "set output " << gp_quote(output.string()) << "\n"
       << "set datafile commentschars '#'\n"
       << "deg = 180.0 / pi\n"
       << "set grid lc rgb '#d0d0d0'\n"
       << "set termoption noenhanced\n"
       << "set key top right font ',7' samplen 2 spacing 0.9 opaque box lc rgb '#c0c0c0'\n"
       << "set style line 1 lc rgb '#1f77b4' lw 1.0\n"       // commanded, drawn over
       << "set style line 2 lc rgb '#ff7f0e' lw 2.5\n"       // measured
       << "set style line 3 lc rgb '#d62728' lw 1.2 dt 2\n"  // limits
       << "set multiplot title "
       << gp_dquote("kr210ctl run " + options.telemetry +
                    (runs.size() > 1 ? "\n" + std::to_string(runs.size()) +
                                           " runs, dotted lines where each run starts"
                                     : std::string()))
       << "\n";
    // Run boundaries in every time panel (gnuplot keeps arrows across the multiplot panels).
    for (std::size_t i = 1; i < runs.size(); ++i)
      gp << "set arrow " << i << " from first " << num(runs[i].t_start_s) << ", graph 0 to first "
         << num(runs[i].t_start_s) << ", graph 1 nohead lc rgb '#505050' lw 1 dt 3 front\n";
    const char* panel_titles[4] = {"position [deg]", "velocity [deg/s]", "acceleration [deg/s^2]",
                                   "following error q_cmd - q [mrad]"};
    for (int r = 0; r < n; ++r) {
      const int j = options.joints[static_cast<std::size_t>(r)];
      const auto k = static_cast<Eigen::Index>(j - 1);
      const std::string file =
          gp_quote((data_dir / ("joint_" + std::to_string(j) + ".dat")).string());
      const double y0 = row_h * (n - r);
      for (int c = 0; c < 4; ++c) {
        gp << "set origin " << num(0.25 * c) << ',' << num(y0) << "\nset size 0.25," << num(row_h)
           << "\nset title " << gp_quote("joint " + std::to_string(j) + " " + panel_titles[c])
           << "\n"
           << (r + 1 == n ? "set xlabel 't [s]'\n" : "unset xlabel\n");
        if (c == 0) {
          gp << "plot " << file << " u 1:($3*deg) w l ls 2 t 'measured', " << file
             << " u 1:($2*deg) w l ls 1 t 'commanded', " << num(limits.lower_rad[k])
             << "*deg w l ls 3 t 'limits', " << num(limits.upper_rad[k])
             << "*deg w l ls 3 notitle\n";
        } else if (c == 1) {
          const double v = limits.velocity_rad_s[k];
          gp << "plot " << file << " u 1:($5*deg) w l ls 2 t 'measured', " << file
             << " u 1:($4*deg) w l ls 1 t 'commanded', " << num(v) << "*deg w l ls 3 t 'limits', "
             << num(-v) << "*deg w l ls 3 notitle\n";
        } else if (c == 2) {
          const double a = limits.acceleration_rad_s2[k];
          gp << "plot " << file << " u 1:($7*deg) w l ls 2 t 'measured (d/dt of qd)', " << file
             << " u 1:($6*deg) w l ls 1 t 'commanded'";
          if (a > 0.0)
            gp << ", " << num(a) << "*deg w l ls 3 t 'limits', " << num(-a)
               << "*deg w l ls 3 notitle";
          gp << "\n";
        } else {
          gp << "plot " << file << " u 1:($8*1000) w l ls 2 t 'q_cmd - q'\n";
        }
      }
    }
    // Phase timeline with the phase names of control/phase.hpp on the y axis.
    // Each run's result, written along the top of the phase panel from the run's start, cut to
    // the room the run has (about 5 px a character at 7 pt).
    const double span_s = std::max(t.back() - t.front(), 1e-9);
    const double panel_px = width_px * (stepped ? 0.75 : 0.5) * 0.85;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const auto& r = runs[i];
      const double room_s = (i + 1 < runs.size() ? runs[i + 1].t_start_s : t.back()) - r.t_start_s;
      const auto chars = static_cast<std::size_t>(std::max(6.0, panel_px * room_s / span_s / 5.0));
      std::string text =
          (runs.size() > 1 ? std::to_string(r.run) + ": " : std::string()) + r.summary();
      if (text.size() > chars)
        text = text.substr(0, chars - 2) + "..";
      gp << "set label " << 100 + i << " " << gp_quote(text) << " at first " << num(r.t_start_s)
         << ", graph 0.95 offset 0.3,0 left font ',7' tc rgb "
         << (r.result == telemetry::RunResult::placed ? "'#1a7f37'" : "'#c62828'") << " front\n";
    }
    gp << "unset key\n";
    // Without a latency panel (stepped clock) the phase timeline takes its place.
    const double phase_width = stepped ? 0.75 : 0.5;
    gp << "set origin 0,0\nset size " << num(phase_width) << "," << num(row_h) << "\nset title "
       << gp_quote(runs.size() > 1 ? "task phase and the result of each run" : "task phase")
       << "\n"
       // Headroom above the last phase for the run labels.
       << "set xlabel 't [s]'\nset yrange [-0.5:" << control::kPhaseCount + 1.0 << "]\nset ytics ("
       << phase_tics() << ") font ',7'\n"
       << "plot " << gp_quote((data_dir / "phases.dat").string())
       << " u 1:2 w steps ls 1 lw 2 notitle\n"
       << "set ytics autofreq font ',9'\nset autoscale y\n";
    for (std::size_t i = 0; i < runs.size(); ++i)
      gp << "unset label " << 100 + i << "\n";
    gp << "unset arrow\n";
    const auto hist_panel = [&](double x, const std::string& title, const std::string& file,
                                const Histogram& h) {
      gp << "set origin " << num(x) << ",0\nset size 0.25," << num(row_h) << "\nset title "
         << gp_quote(title)
         << " font ',8'\nset xlabel '[us]'\nset ylabel 'cycles'\nset logscale y\n"
         << "set xtics font ',7'\n"
         << "set yrange [0.8:*]\nset style fill solid 0.6 border -1\n";
      if (h.bins.empty())
        gp << "set label 1 'no samples' at graph 0.4, graph 0.5\nplot 1 notitle\nunset label 1\n";
      else
        gp << "plot " << gp_quote((data_dir / file).string())
           << " u (($1+$2)/2):3:($2-$1) w boxes lc rgb '#1f77b4' notitle\n";
      gp << "unset logscale y\nunset ylabel\nset autoscale y\n";
    };
    char title[160];
    std::snprintf(title, sizeof title,
                  "wake-up latency: median %.1f, p99 %.1f, max %.1f us; %zu overruns",
                  latency.median, latency.p99, latency.max, overruns);
    if (!stepped)
      hist_panel(0.5, title, "latency.dat", latency);
    std::snprintf(title, sizeof title, "compute per cycle: median %.1f, p99 %.1f, max %.1f us",
                  compute.median, compute.p99, compute.max);
    hist_panel(0.75, title, "compute.dat", compute);
    gp << "unset multiplot\n";
  }

  std::printf("plot data: %s\n", data_dir.string().c_str());
  if (!options.render)
    return kExitOk;
  // gnuplot reads the script; run it directly (no shell), so paths need no quoting.
  const std::string gnuplot = "gnuplot";
  const std::string script_arg = script.string();
  char* argv[] = {const_cast<char*>(gnuplot.c_str()), const_cast<char*>(script_arg.c_str()),
                  nullptr};
  // A picture of an earlier run must not pass for this one's (checked after gnuplot).
  if (std::error_code ec; fs::is_regular_file(output, ec)) {
    fs::remove(output, ec);
  }
  pid_t pid = 0;
  if (posix_spawnp(&pid, "gnuplot", nullptr, nullptr, argv, environ) != 0)
    throw std::runtime_error(
        "cannot run gnuplot: install it (Debian: apt-get install gnuplot-nox, or "
        "tools/install-deps "
        "test); the plot data is in " +
        data_dir.string());
  int status = 0;
  if (waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "kr210ctl plot: gnuplot failed on %s\n", script_arg.c_str());
    return kExitFailure;
  }
  // gnuplot exits 0 even when it could not write the picture (a full disk, a device): check it.
  std::error_code size_error;
  const auto size = fs::file_size(output, size_error);
  if (size_error || size == 0 || !fs::is_regular_file(output)) {
    std::fprintf(stderr, "kr210ctl plot: gnuplot did not write the picture %s%s%s\n",
                 output.string().c_str(), size_error ? ": " : "",
                 size_error ? size_error.message().c_str() : "");
    return kExitFailure;
  }
  std::printf("plot: %s\n", output.string().c_str());
  return kExitOk;
}

const Registrar cmd_plot_registrar{
    "plot", "Plot a telemetry file: joint curves against the limits, following error, loop latency",
    [](CLI::App& app) -> Runner {
      auto options = std::make_shared<PlotOptions>();
      app.add_option("telemetry", options->telemetry, "Telemetry CSV (kr210ctl --telemetry)")
          ->required()
          ->check(CLI::ExistingFile);
      app.add_option("-o,--output", options->output,
                     "Picture to write, .png or .svg (default: TELEMETRY with .png)");
      app.add_option("--joints", options->joints, "Joints to plot, e.g. 1,2,3 (default: all)")
          ->delimiter(',')
          ->check(integer_in(1, 6));
      app.add_option("--config", options->config, "Robot config with the limits")
          ->check(CLI::ExistingFile);
      app.add_option("--data-out", options->data_dir,
                     "Folder for the plotted data and the gnuplot script (default: OUTPUT "
                     "without extension + _data)");
      app.add_option("--points", options->buckets,
                     "Curve buckets per joint; each keeps its extremes")
          ->check(integer_in(10, 1000000));
      app.add_flag("!--no-render", options->render,
                   "Write the data and the script only, do not run gnuplot");
      return [options] {
        if (options->joints.empty())
          options->joints = {1, 2, 3, 4, 5, 6};
        std::sort(options->joints.begin(), options->joints.end());
        options->joints.erase(std::unique(options->joints.begin(), options->joints.end()),
                              options->joints.end());
        return run_plot(*options);
      };
    }};

}  // namespace
}  // namespace kr210::cli
