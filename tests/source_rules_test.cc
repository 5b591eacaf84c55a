// Rules of the source tree that the compiler does not check
// (ARCHITECTURE.md): the layer rule on includes, backends that never
// include each other, no library code reaching into the simulator, and no
// function longer than 120 lines outside tests. Each test reads the
// checked-in sources under AUVSLAM_SOURCE_DIR and names every offending
// file and line.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

const fs::path kRoot = AUVSLAM_SOURCE_DIR;

// The layers, lowest first; an include may only point at its own layer or
// a lower one.
const std::map<std::string, int> kLayer = {{"datasets", 0}, {"filters", 1},
                                           {"frontend", 2}, {"backend", 3},
                                           {"tools", 4},    {"tests", 5}};

struct Source {
  std::string path;  // relative to the root, '/'-separated
  std::string text;
};

bool IsTest(const std::string& path) {
  return path.rfind("tests/", 0) == 0 ||
         path.find("_test.cc") != std::string::npos;
}

std::vector<Source> ReadSources() {
  std::vector<Source> out;
  for (const char* top :
       {"datasets", "filters", "frontend", "backend", "tools", "tests"}) {
    for (const auto& e : fs::recursive_directory_iterator(kRoot / top)) {
      const std::string ext = e.path().extension().string();
      if (!e.is_regular_file() || (ext != ".cc" && ext != ".h")) continue;
      std::ifstream in(e.path());
      std::stringstream ss;
      ss << in.rdbuf();
      out.push_back({fs::relative(e.path(), kRoot).generic_string(), ss.str()});
    }
  }
  return out;
}

std::string Top(const std::string& path) {
  return path.substr(0, path.find('/'));
}

// The family folder of a backend file ("" for backend/backend.h itself).
std::string Family(const std::string& path) {
  const size_t a = path.find('/');
  const size_t b = path.find('/', a + 1);
  return b == std::string::npos ? "" : path.substr(a + 1, b - a - 1);
}

struct Include {
  int line;
  std::string target;
};

std::vector<Include> ProjectIncludes(const std::string& text) {
  static const std::regex kInclude(R"(^\s*#\s*include\s*"([^"]+)\")");
  std::vector<Include> out;
  std::istringstream in(text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    std::smatch m;
    if (std::regex_search(line, m, kInclude)) out.push_back({n, m[1]});
  }
  return out;
}

TEST(SourceRules, IncludesPointDownTheLayers) {
  std::vector<std::string> bad;
  for (const Source& s : ReadSources()) {
    const int from = kLayer.at(Top(s.path));
    for (const Include& inc : ProjectIncludes(s.text)) {
      auto it = kLayer.find(Top(inc.target));
      if (it == kLayer.end()) continue;  // not a project header
      if (it->second > from)
        bad.push_back(s.path + ":" + std::to_string(inc.line) + " includes " +
                      inc.target);
    }
  }
  EXPECT_TRUE(bad.empty()) << ::testing::PrintToString(bad);
}

TEST(SourceRules, BackendsNeverIncludeEachOther) {
  std::vector<std::string> bad;
  for (const Source& s : ReadSources()) {
    if (Top(s.path) != "backend") continue;
    const std::string family = Family(s.path);
    for (const Include& inc : ProjectIncludes(s.text)) {
      if (Top(inc.target) != "backend") continue;
      const std::string to = Family(inc.target);
      if (!to.empty() && to != family)
        bad.push_back(s.path + ":" + std::to_string(inc.line) + " includes " +
                      inc.target);
    }
  }
  EXPECT_TRUE(bad.empty()) << ::testing::PrintToString(bad);
}

// The simulator writes datasets; nothing a run uses may depend on it
// (a backend cannot tell simulated from real data). Tests may build worlds
// with it, and `auvslam simulate` runs it.
// The simulator is a dataset source like the importers: only `simulate` and
// the realisation cache of `compare --scenario` run it.
TEST(SourceRules, OnlyTestsAndTheSimulatingCommandsIncludeTheSimulator) {
  std::vector<std::string> bad;
  for (const Source& s : ReadSources()) {
    if (IsTest(s.path) || s.path.rfind("datasets/sim/", 0) == 0 ||
        s.path == "tools/cmd_simulate.cc" || s.path == "tools/dataset_cache.cc")
      continue;
    for (const Include& inc : ProjectIncludes(s.text))
      if (inc.target.rfind("datasets/sim/", 0) == 0)
        bad.push_back(s.path + ":" + std::to_string(inc.line) + " includes " +
                      inc.target);
  }
  EXPECT_TRUE(bad.empty()) << ::testing::PrintToString(bad);
}

// Comments, string and character literals blanked (newlines kept), so that
// braces inside them do not count.
std::string StripCommentsAndLiterals(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  size_t i = 0;
  const size_t n = s.size();
  auto keep_newlines = [&](size_t from, size_t to) {
    for (size_t k = from; k < to && k < n; ++k)
      if (s[k] == '\n') out += '\n';
  };
  while (i < n) {
    if (s.compare(i, 2, "//") == 0) {
      i = s.find('\n', i);
      if (i == std::string::npos) i = n;
    } else if (s.compare(i, 2, "/*") == 0) {
      size_t j = s.find("*/", i + 2);
      j = j == std::string::npos ? n : j + 2;
      keep_newlines(i, j);
      i = j;
    } else if (s.compare(i, 2, "R\"") == 0) {
      const size_t open = s.find('(', i);
      const std::string close = ")" + s.substr(i + 2, open - i - 2) + "\"";
      size_t j = s.find(close, open);
      j = j == std::string::npos ? n : j + close.size();
      out += "\"\"";
      keep_newlines(i, j);
      i = j;
    } else if (s[i] == '"' || s[i] == '\'') {
      const char q = s[i];
      size_t j = i + 1;
      while (j < n && s[j] != q && s[j] != '\n') j += s[j] == '\\' ? 2 : 1;
      out += q;
      out += q;
      i = j + 1;
    } else {
      out += s[i++];
    }
  }
  return out;
}

struct Block {
  int first_line, last_line;
  std::string head;
};

// Outermost function bodies: a `{` whose preceding text (back to the last
// `;`, `{` or `}`) ends a parameter list, and which is not a control
// statement; lambdas and local blocks count as part of their function.
std::vector<Block> FunctionBodies(const std::string& code) {
  static const std::regex kControl(
      R"(^\s*(if|for|while|switch|catch|do|else)\b)");
  static const std::regex kSignatureEnd(
      R"(\)\s*(const)?\s*(noexcept)?\s*(override|final)?\s*$)");
  static const std::regex kCtorInit(R"(\)\s*:\s*[\s\S]*$)");
  std::vector<Block> out;
  struct Open {
    int line;
    bool function;
    std::string head;
  };
  std::vector<Open> stack;
  int line = 1;
  size_t last_stop = 0;
  for (size_t i = 0; i < code.size(); ++i) {
    const char c = code[i];
    if (c == '\n') {
      ++line;
    } else if (c == '{') {
      std::string head = code.substr(last_stop, i - last_stop);
      const size_t nl = head.find_last_of('\n');
      const std::string last_line =
          nl == std::string::npos ? head : head.substr(nl + 1);
      const bool signature = std::regex_search(head, kSignatureEnd) ||
                             (head.find('(') != std::string::npos &&
                              std::regex_search(head, kCtorInit));
      bool inside = false;
      for (const Open& o : stack) inside = inside || o.function;
      stack.push_back({line,
                       signature && !inside &&
                           !std::regex_search(last_line, kControl) &&
                           !std::regex_search(head, kControl),
                       last_line});
      last_stop = i + 1;
    } else if (c == '}' || c == ';') {
      if (c == '}' && !stack.empty()) {
        if (stack.back().function)
          out.push_back({stack.back().line, line, stack.back().head});
        stack.pop_back();
      }
      last_stop = i + 1;
    }
  }
  return out;
}

// Statements (text between `;`, `{` and `}`) that draw more than one random
// number, as "LINE: DRAWS". Draws are Rng calls and the vector helpers of
// datasets/random.h.
std::vector<std::string> StatementsWithSeveralDraws(const std::string& code) {
  static const std::regex kDraw(
      R"((\.|->)\s*(Gaussian|Uniform|UniformInt|NextU64)\s*\(|\b(GaussianVector|UniformVector)\s*<)");
  std::vector<std::string> out;
  int line = 1, start_line = 1;
  size_t start = 0;
  for (size_t i = 0; i <= code.size(); ++i) {
    if (i < code.size() && code[i] != ';' && code[i] != '{' && code[i] != '}') {
      if (code[i] == '\n') ++line;
      continue;
    }
    const std::string stmt = code.substr(start, i - start);
    const auto n =
        std::distance(std::sregex_iterator(stmt.begin(), stmt.end(), kDraw),
                      std::sregex_iterator());
    if (n > 1) {
      const size_t lead = stmt.find_first_not_of(" \n\t");
      const int first =
          start_line +
          static_cast<int>(std::count(
              stmt.begin(),
              stmt.begin() + (lead == std::string::npos ? 0 : lead), '\n'));
      out.push_back(std::to_string(first) + ": " + std::to_string(n));
    }
    start = i + 1;
    start_line = line;
  }
  return out;
}

TEST(SourceRules, SeveralDrawsFindsUnsequencedDrawsOnly) {
  const std::string code =
      "void F(Rng& rng, Rng* p) {\n"
      "  const Eigen::Vector3d v(rng.Gaussian(), rng.Gaussian(),\n"
      "                          p->Uniform(0, 1));\n"
      "  const double a = rng.Uniform();\n"
      "  const double b = rng.Gaussian(0, 2);\n"
      "  x = GaussianVector<3>(rng) + UniformVector<3>(rng);\n"
      "  y = GaussianVector<3>(rng).cwiseProduct(w);\n"
      "}\n";
  EXPECT_EQ(StatementsWithSeveralDraws(code),
            (std::vector<std::string>{"2: 3", "6: 2"}));
}

// A statement draws at most once outside tests: the order of several draws
// in one expression is the compiler's (GCC evaluates arguments right to
// left, clang left to right), and a seed must give the same outputs
// whichever compiler built the program (datasets/random.h).
TEST(SourceRules, NoStatementDrawsTwiceOutsideTests) {
  std::vector<std::string> bad;
  for (const Source& s : ReadSources()) {
    if (IsTest(s.path)) continue;
    for (const std::string& where :
         StatementsWithSeveralDraws(StripCommentsAndLiterals(s.text)))
      bad.push_back(s.path + ":" + where + " draws");
  }
  EXPECT_TRUE(bad.empty()) << ::testing::PrintToString(bad);
}

TEST(SourceRules, FunctionBodiesFindsFunctionsNotControlBlocks) {
  const std::string code =
      "int F(int a) {\n"
      "  if (a) {\n"
      "    return 1;\n"
      "  }\n"
      "  auto g = [](int b) { return b; };\n"
      "  return g(a);\n"
      "}\n"
      "struct S {\n"
      "  S() : x(1) {}\n"
      "  int x;\n"
      "};\n";
  const std::vector<Block> b = FunctionBodies(StripCommentsAndLiterals(code));
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].first_line, 1);
  EXPECT_EQ(b[0].last_line, 7);
  EXPECT_EQ(b[1].first_line, 9);
}

constexpr int kMaxFunctionLines = 120;

TEST(SourceRules, NoFunctionLongerThan120LinesOutsideTests) {
  std::vector<std::string> bad;
  for (const Source& s : ReadSources()) {
    if (IsTest(s.path)) continue;
    for (const Block& b : FunctionBodies(StripCommentsAndLiterals(s.text))) {
      const int lines = b.last_line - b.first_line + 1;
      if (lines > kMaxFunctionLines)
        bad.push_back(s.path + ":" + std::to_string(b.first_line) + " (" +
                      std::to_string(lines) + " lines)");
    }
  }
  EXPECT_TRUE(bad.empty()) << ::testing::PrintToString(bad);
}

}  // namespace
