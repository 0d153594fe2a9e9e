#include "graspvision/experiments/report.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <sys/wait.h>

#include "graspvision/core/error.h"
#include "graspvision/core/io.h"

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

namespace graspvision::experiments {
namespace {

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string Num(double v) {
  if (!std::isfinite(v)) return "nan";
  std::ostringstream os;
  os << std::setprecision(10) << v;
  return os.str();
}

std::string GnuplotString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

Json FigureJson(const Figure& f) {
  Json j;
  j["id"] = f.id;
  j["title"] = f.title;
  j["x_label"] = f.x_label;
  j["y_label"] = f.y_label;
  j["caption"] = f.caption;
  j["series"] = Json::array();
  for (const auto& s : f.series) j["series"].push_back({{"label", s.label}, {"x", JsonVector(s.x)}, {"y", JsonVector(s.y)}});
  return j;
}

void CheckId(const std::string& id) {
  GV_CHECK_ARG(!id.empty(), "report: figure/table id is empty");
  for (char c : id)
    GV_CHECK_ARG(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-', "report: id '", id,
                 "' may hold letters, digits, '_' and '-' only");
}

// Runs gnuplot on a script file; the PNG appears atomically (gnuplot writes a temporary that is
// renamed only when gnuplot succeeded).
void RunGnuplot(const std::string& script_path, const std::string& tmp_png, const std::string& png) {
  const std::string cmd = "gnuplot " + script_path + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) throw Error("report: cannot start gnuplot");
  std::string output;
  char buf[512];
  while (fgets(buf, sizeof buf, pipe)) output += buf;
  const int status = pclose(pipe);
  if (status != 0) {
    std::remove(tmp_png.c_str());
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
      throw Error("report: gnuplot is not installed (scripts/setup.sh installs gnuplot-nox)");
    throw Error("report: gnuplot failed on " + script_path + ": " + output.substr(0, 300));
  }
  if (std::rename(tmp_png.c_str(), png.c_str()) != 0) throw DataError(png + ": cannot write");
}

}  // namespace

std::string FigureCsv(const Figure& f) {
  std::ostringstream os;
  os << "series," << CsvField(f.x_label) << "," << CsvField(f.y_label) << "\n";
  for (const auto& s : f.series) {
    GV_CHECK_ARG(s.x.size() == s.y.size(), "figure ", f.id, ": series '", s.label, "' has ", s.x.size(), " x and ",
                 s.y.size(), " y values");
    for (size_t i = 0; i < s.x.size(); ++i) os << CsvField(s.label) << "," << Num(s.x[i]) << "," << Num(s.y[i]) << "\n";
  }
  return os.str();
}

std::string TableCsv(const Table& t) {
  std::ostringstream os;
  for (size_t i = 0; i < t.header.size(); ++i) os << (i ? "," : "") << CsvField(t.header[i]);
  os << "\n";
  for (const auto& row : t.rows) {
    for (size_t i = 0; i < row.size(); ++i) os << (i ? "," : "") << CsvField(row[i]);
    os << "\n";
  }
  return os.str();
}

std::string GnuplotScript(const Figure& f, const std::string& dat_path, const std::string& png_path) {
  std::ostringstream gp;
  gp << "set terminal pngcairo size 900,540 noenhanced font 'DejaVu Sans,11'\n"
     << "set output " << GnuplotString(png_path) << "\n"
     << "set title " << GnuplotString(f.title) << "\n"
     << "set xlabel " << GnuplotString(f.x_label) << "\n"
     << "set ylabel " << GnuplotString(f.y_label) << "\n"
     << "set grid lc rgb '#dddddd'\nset key outside right top\nset border lw 1.2\n"
     << "set datafile missing 'nan'\n";
  if (f.log_x) gp << "set logscale x\n";
  if (f.y_max > f.y_min) gp << "set yrange [" << Num(f.y_min) << ":" << Num(f.y_max) << "]\n";
  gp << "plot ";
  int index = 0;
  bool first = true;
  for (const auto& s : f.series) {
    gp << (first ? "" : ", \\\n     ") << GnuplotString(dat_path) << " index " << index++
       << " using 1:2 with linespoints lw 2 pt 7 ps 0.8 title " << GnuplotString(s.label);
    first = false;
  }
  for (const auto& [label, y] : f.hlines) {
    gp << (first ? "" : ", \\\n     ") << Num(y) << " with lines dt 2 lw 1.5 lc rgb '#888888' title "
       << GnuplotString(label);
    first = false;
  }
  gp << "\n";
  return gp.str();
}

std::string Base64(const std::string& in) {
  static const char* kTable = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8) |
                       static_cast<unsigned char>(in[i + 2]);
    out += {kTable[(v >> 18) & 63], kTable[(v >> 12) & 63], kTable[(v >> 6) & 63], kTable[v & 63]};
  }
  if (i + 1 == in.size()) {
    const unsigned v = static_cast<unsigned char>(in[i]) << 16;
    out += {kTable[(v >> 18) & 63], kTable[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8);
    out += {kTable[(v >> 18) & 63], kTable[(v >> 12) & 63], kTable[(v >> 6) & 63], '='};
  }
  return out;
}

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

Json RunEnvironment() {
  std::string cpu = "unknown";
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);)
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      cpu = line.substr(line.find(':') + 1);
      cpu.erase(0, cpu.find_first_not_of(" \t"));
      break;
    }
  return {{"opencv", CV_VERSION},
          {"cpu_dispatch", cv::getCPUFeaturesLine()},
          {"cpu", cpu},
          {"threads", cv::getNumThreads()}};
}

ReportFiles WriteReport(const Report& report, const std::string& out_dir) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  GV_CHECK_DATA(!ec && std::filesystem::is_directory(out_dir), out_dir, ": cannot create output folder");
  ReportFiles files;
  Json doc;
  doc["title"] = report.title;
  doc["summary"] = report.summary;
  const Json env = RunEnvironment();
  doc["environment"] = env;
  doc["figures"] = Json::array();
  doc["tables"] = Json::array();

  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << HtmlEscape(report.title)
       << "</title>\n<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}"
          "figure{margin:2em 0}figcaption{color:#555}table{border-collapse:collapse;margin:1em 0}"
          "td,th{border:1px solid #ccc;padding:4px 10px;text-align:right}th{background:#f3f3f3}"
          "img{max-width:100%}</style></head><body>\n<h1>"
       << HtmlEscape(report.title) << "</h1>\n<p>" << HtmlEscape(report.intro) << "</p>\n"
       << "<p class=\"environment\">Run on " << HtmlEscape(env["cpu"].get<std::string>()) << ", OpenCV "
       << HtmlEscape(env["opencv"].get<std::string>()) << " with " << env["threads"].get<int>()
       << " threads; its CPU dispatch: " << HtmlEscape(env["cpu_dispatch"].get<std::string>())
       << " ('*' a dispatched path, '?' one this CPU lacks). Runs compare only where this line agrees.</p>\n";

  for (const auto& t : report.tables) {
    CheckId(t.id);
    const std::string csv = out_dir + "/" + t.id + ".csv";
    WriteFileAtomic(csv, TableCsv(t));
    files.csv.push_back(csv);
    doc["tables"].push_back({{"id", t.id}, {"title", t.title}, {"header", t.header}, {"rows", t.rows}});
    html << "<h2>" << HtmlEscape(t.title) << "</h2>\n<table class=\"result\" id=\"" << t.id << "\"><tr>";
    for (const auto& h : t.header) html << "<th>" << HtmlEscape(h) << "</th>";
    html << "</tr>\n";
    for (const auto& row : t.rows) {
      html << "<tr>";
      for (const auto& c : row) html << "<td>" << HtmlEscape(c) << "</td>";
      html << "</tr>\n";
    }
    html << "</table>\n<p>" << HtmlEscape(t.caption) << "</p>\n";
  }

  for (const auto& f : report.figures) {
    CheckId(f.id);
    const std::string csv = out_dir + "/" + f.id + ".csv";
    WriteFileAtomic(csv, FigureCsv(f));
    files.csv.push_back(csv);
    // gnuplot data: one block per series, separated by two blank lines (gnuplot's `index`).
    std::ostringstream dat;
    for (const auto& s : f.series) {
      dat << "# " << s.label << "\n";
      for (size_t i = 0; i < s.x.size(); ++i) dat << Num(s.x[i]) << " " << Num(s.y[i]) << "\n";
      dat << "\n\n";
    }
    const std::string dat_path = out_dir + "/" + f.id + ".dat";
    const std::string png = out_dir + "/" + f.id + ".png";
    const std::string tmp_png = png + ".tmp.png";
    const std::string gp_path = out_dir + "/" + f.id + ".gp";
    WriteFileAtomic(dat_path, dat.str());
    WriteFileAtomic(gp_path, GnuplotScript(f, dat_path, tmp_png));
    RunGnuplot(gp_path, tmp_png, png);
    files.plots.push_back(png);
    doc["figures"].push_back(FigureJson(f));
    html << "<figure class=\"plot\" id=\"" << f.id << "\"><img alt=\"" << HtmlEscape(f.title)
         << "\" src=\"data:image/png;base64," << Base64(ReadFile(png)) << "\"><figcaption>" << HtmlEscape(f.caption)
         << "</figcaption></figure>\n";
  }

  if (!report.pictures.empty()) html << "<h2>Sample frames</h2>\n";
  for (const auto& p : report.pictures) {
    const bool jpeg = p.path.size() > 4 && (p.path.substr(p.path.size() - 4) == ".jpg");
    html << "<figure class=\"picture\"><img alt=\"" << HtmlEscape(p.title) << "\" src=\"data:image/"
         << (jpeg ? "jpeg" : "png") << ";base64," << Base64(ReadFile(p.path)) << "\"><figcaption>"
         << HtmlEscape(p.title) << "</figcaption></figure>\n";
    doc["pictures"].push_back({{"title", p.title}, {"path", p.path}});
  }
  // A marker the browser check reads back: how many embedded images decoded.
  html << "<script>window.addEventListener('load',function(){var n=0;"
          "document.querySelectorAll('figure img').forEach(function(i){if(i.complete&&i.naturalWidth>0)n++;});"
          "document.body.setAttribute('data-images-decoded',n);});</script>\n"
       << "</body></html>\n";
  files.html = out_dir + "/report.html";
  files.json = out_dir + "/report.json";
  WriteFileAtomic(files.html, html.str());
  WriteFileAtomic(files.json, doc.dump(2) + "\n");
  return files;
}

}  // namespace graspvision::experiments
