// The host programs' shared code (host/): the command-line parser (host/cli/mpic/cli/args.hpp)
// with its typed options, ranges, flags, help, required options, positional arguments and
// error messages; and the shape dispatch (host/shapes/mpic/host/shapes.hpp), which maps a
// run-time (scalar, N, NV) to the listed compile-time shape and nothing else.
#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "mpic/cli/args.hpp"
#include "mpic/host/shapes.hpp"

namespace {

using mpic::cli::ArgParser;
using mpic::cli::Parse;

/// argv of a program "prog" with the given arguments.
struct Argv {
  explicit Argv(std::vector<std::string> a) : args(std::move(a)) {
    ptrs.push_back("prog");
    for (const std::string& s : args) ptrs.push_back(s.c_str());
  }
  int argc() const { return static_cast<int>(ptrs.size()); }
  const char* const* argv() const { return ptrs.data(); }
  std::vector<std::string> args;
  std::vector<const char*> ptrs;
};

enum class Color { kRed, kGreen, kBlue };

struct Parsed {
  int n = -1;
  double x = -1.0;
  Color color = Color::kRed;
  std::string url;
  bool fast = false;
  std::vector<std::string> files;
};

/// A parser with one option of each kind.
ArgParser parser(Parsed& p) {
  ArgParser a;
  a.help({"-h", "--help"})
      .flag("--fast", &p.fast)
      .integer("--n", 2, 6, &p.n)
      .required()
      .number("--x", 0.5, 10.0, &p.x)
      .choice<Color>("--color", {{"red", Color::kRed}, {"green", Color::kGreen}, {"blue", Color::kBlue}}, &p.color)
      .text("--url", &p.url)
      .required()
      .positional([&p](const std::string& f) {
        if (f == "bad") return std::string("no such file 'bad'");
        p.files.push_back(f);
        return std::string();
      });
  return a;
}

/// parse() of args, its error ("" if none).
std::pair<Parse, std::string> run(std::vector<std::string> args, Parsed* out = nullptr) {
  Parsed p;
  ArgParser a = parser(p);
  const Argv v(std::move(args));
  const Parse r = a.parse(v.argc(), v.argv());
  if (out != nullptr) *out = p;
  return {r, r == Parse::kError ? a.error() : std::string()};
}

TEST(HostCli, TypedOptionsFlagsAndPositionalsAreStored) {
  Parsed p;
  const auto r = run({"a.json", "--n", "4", "--fast", "--x", "2.5", "--color", "blue", "--url", "memq://", "b"}, &p);
  ASSERT_EQ(r.first, Parse::kOk) << r.second;
  EXPECT_EQ(p.n, 4);
  EXPECT_DOUBLE_EQ(p.x, 2.5);
  EXPECT_EQ(p.color, Color::kBlue);
  EXPECT_EQ(p.url, "memq://");
  EXPECT_TRUE(p.fast);
  EXPECT_EQ(p.files, (std::vector<std::string>{"a.json", "b"}));
}

TEST(HostCli, UntouchedOptionsKeepTheirDefaults) {
  Parsed p;
  ASSERT_EQ(run({"--n", "2", "--url", "u"}, &p).first, Parse::kOk);
  EXPECT_DOUBLE_EQ(p.x, -1.0);
  EXPECT_EQ(p.color, Color::kRed);
  EXPECT_FALSE(p.fast);
  EXPECT_TRUE(p.files.empty());
}

TEST(HostCli, IntegersWantTheWholeTextInRange) {
  EXPECT_EQ(run({"--n", "x"}).second, "--n wants an integer in 2..6, got 'x'");
  EXPECT_EQ(run({"--n", "1"}).second, "--n wants an integer in 2..6, got '1'");
  EXPECT_EQ(run({"--n", "7"}).second, "--n wants an integer in 2..6, got '7'");
  EXPECT_EQ(run({"--n", "3x"}).second, "--n wants an integer in 2..6, got '3x'");
  EXPECT_EQ(run({"--n", ""}).second, "--n wants an integer in 2..6, got ''");
  EXPECT_EQ(run({"--n", "0x3"}).second, "--n wants an integer in 2..6, got '0x3'");
  EXPECT_EQ(run({"--n", "99999999999999999999"}).second,
            "--n wants an integer in 2..6, got '99999999999999999999'");  // beyond long: ERANGE
  Parsed p;
  ASSERT_EQ(run({"--n", " +3", "--url", "u"}, &p).first, Parse::kOk);  // strtol's blanks and sign
  EXPECT_EQ(p.n, 3);
}

TEST(HostCli, NumbersWantTheWholeTextInRangeAndNotNaN) {
  const std::string want = "--x wants a number in [0.500000, 10.000000], got '";
  for (const char* bad : {"abc", "0.4", "10.5", "nan", "inf", "1e400", "2.5s", ""})
    EXPECT_EQ(run({"--x", bad}).second, want + bad + "'") << bad;
  Parsed p;
  ASSERT_EQ(run({"--x", "1e1", "--n", "2", "--url", "u"}, &p).first, Parse::kOk);  // both ends included
  EXPECT_DOUBLE_EQ(p.x, 10.0);
}

TEST(HostCli, ChoicesNameTheirWords) {
  EXPECT_EQ(run({"--color", "pink"}).second, "--color wants red, green or blue, got 'pink'");
  EXPECT_EQ(ArgParser::word_list({"a"}), "a");
  EXPECT_EQ(ArgParser::word_list({"a", "b"}), "a or b");
  EXPECT_EQ(ArgParser::word_list({"a", "b", "c", "d"}), "a, b, c or d");
}

TEST(HostCli, AValueOptionTakesTheNextArgumentWhateverItIs) {
  Parsed p;
  ASSERT_EQ(run({"--url", "--n", "--n", "5"}, &p).first, Parse::kOk);
  EXPECT_EQ(p.url, "--n");
  EXPECT_EQ(p.n, 5);
  EXPECT_EQ(run({"--n", "--help"}).second, "--n wants an integer in 2..6, got '--help'");
  EXPECT_EQ(run({"--n", "3", "--url"}).second, "--url needs a value");
}

TEST(HostCli, RequiredOptionsAreCheckedInDeclarationOrderAndEmptyTextIsMissing) {
  EXPECT_EQ(run({}).second, "missing --n");
  EXPECT_EQ(run({"--url", "u"}).second, "missing --n");
  EXPECT_EQ(run({"--n", "3"}).second, "missing --url");
  EXPECT_EQ(run({"--n", "3", "--url", ""}).second, "missing --url");
  EXPECT_EQ(run({"--n", "3", "--url", "u", "--url", ""}).second, "missing --url");  // the last one counts
  Parsed p;
  ArgParser a = parser(p);
  const Argv v({"--n", "3", "--url", "u"});
  ASSERT_EQ(a.parse(v.argc(), v.argv()), Parse::kOk);
  EXPECT_TRUE(a.given("--n"));
  EXPECT_TRUE(a.given("--url"));
  EXPECT_FALSE(a.given("--x"));
  EXPECT_FALSE(a.given("--fast"));
  EXPECT_FALSE(a.given("--nonesuch"));
}

TEST(HostCli, HelpStopsTheParseWhereItStands) {
  EXPECT_EQ(run({"--help"}).first, Parse::kHelp);  // required options not checked
  EXPECT_EQ(run({"-h", "--n", "x"}).first, Parse::kHelp);  // later errors not seen
  const auto r = run({"--n", "x", "--help"});          // earlier ones are
  EXPECT_EQ(r.first, Parse::kError);
  EXPECT_EQ(r.second, "--n wants an integer in 2..6, got 'x'");
}

TEST(HostCli, UnknownArgumentsAndPositionalErrors) {
  EXPECT_EQ(run({"--bogus"}).second, "unknown option '--bogus'");
  EXPECT_EQ(run({"-"}).second, "unknown option '-'");
  EXPECT_EQ(run({"bad"}).second, "no such file 'bad'");
  Parsed p;
  ASSERT_EQ(run({"", "--n", "2", "--url", "u"}, &p).first, Parse::kOk);  // an empty argument is positional
  EXPECT_EQ(p.files, (std::vector<std::string>{""}));

  // Without a positional handler every non-option is unknown; the program may word it.
  bool flag = false;
  ArgParser a;
  a.flag("--f", &flag).unknown([](const std::string& arg, bool last) {
    return (last ? "last " : "inner ") + arg;
  });
  const Argv v1({"x", "--f"});
  EXPECT_EQ(a.parse(v1.argc(), v1.argv()), Parse::kError);
  EXPECT_EQ(a.error(), "inner x");
  const Argv v2({"--f", "y"});
  EXPECT_EQ(a.parse(v2.argc(), v2.argv()), Parse::kError);
  EXPECT_EQ(a.error(), "last y");
  EXPECT_TRUE(flag);
  const Argv v3({"--f"});
  EXPECT_EQ(a.parse(v3.argc(), v3.argv()), Parse::kOk);
  EXPECT_EQ(a.error(), "");
}

TEST(HostCli, ProgramCheckedValues) {
  int joints = 0;
  ArgParser a;
  a.value("--joints", [&joints](const std::string& v) {
    if (v != "three") return "--joints: not three: " + v;
    joints = 3;
    return std::string();
  });
  const Argv ok({"--joints", "three"});
  ASSERT_EQ(a.parse(ok.argc(), ok.argv()), Parse::kOk);
  EXPECT_EQ(joints, 3);
  EXPECT_TRUE(a.given("--joints"));
  const Argv bad({"--joints", "3"});
  EXPECT_EQ(a.parse(bad.argc(), bad.argv()), Parse::kError);
  EXPECT_EQ(a.error(), "--joints: not three: 3");
  EXPECT_FALSE(a.given("--joints"));
}

// ------------------------------------------------------------------ shape dispatch
using mpic::host::ScalarKind;
using mpic::host::Shape;
using mpic::host::ShapeList;

template <ScalarKind K>
struct TestShapes {
  using type = ShapeList<Shape<3, 1>, Shape<6, 1>>;
};
template <>
struct TestShapes<ScalarKind::kFixed> {
  using type = mpic::host::AllShapes;
};

/// What a dispatch picked: 100 * N + 10 * NV + scalar (1 fixed, 2 float, 3 double), 0 none.
int picked(ScalarKind k, int n, int nv) {
  return mpic::host::dispatch<TestShapes, int>(k, n, nv, [](auto scalar, auto shape) {
    using S = typename decltype(scalar)::type;
    const int s = std::is_same_v<S, mpic::fx::Fixed<25>> ? 1 : std::is_same_v<S, float> ? 2 : 3;
    return 100 * decltype(shape)::kJoints + 10 * decltype(shape)::kVirtual + s;
  });
}

TEST(HostShapes, DispatchPicksExactlyTheListedShapeOfEachScalar) {
  for (int n = -1; n <= 8; ++n) {
    for (int nv = -1; nv <= 3; ++nv) {
      const bool all = n >= 2 && n <= 6 && nv >= 0 && nv <= 2;
      const bool scenario = (n == 3 || n == 6) && nv == 1;
      EXPECT_EQ(picked(ScalarKind::kFixed, n, nv), all ? 100 * n + 10 * nv + 1 : 0) << n << "," << nv;
      EXPECT_EQ(picked(ScalarKind::kFloat, n, nv), scenario ? 100 * n + 10 * nv + 2 : 0) << n << "," << nv;
      EXPECT_EQ(picked(ScalarKind::kDouble, n, nv), scenario ? 100 * n + 10 * nv + 3 : 0) << n << "," << nv;
      EXPECT_EQ(mpic::host::has_shape<mpic::host::AllShapes>(n, nv), all);
    }
  }
  EXPECT_EQ(picked(static_cast<ScalarKind>(3), 3, 1), 0);  // not a scalar
  EXPECT_EQ(picked(static_cast<ScalarKind>(-1), 3, 1), 0);
}

TEST(HostShapes, ScalarNamesAndTypes) {
  EXPECT_STREQ(mpic::host::scalar_name(ScalarKind::kFixed), "fixed");
  EXPECT_STREQ(mpic::host::scalar_name(ScalarKind::kFloat), "float");
  EXPECT_STREQ(mpic::host::scalar_name(ScalarKind::kDouble), "double");
  EXPECT_STREQ(mpic::host::scalar_name(static_cast<ScalarKind>(7)), "?");
  static_assert(std::is_same_v<mpic::host::ScalarOf<ScalarKind::kFixed>::type, mpic::fx::Fixed<25>>);
  static_assert(std::is_same_v<mpic::host::ScalarOf<ScalarKind::kFloat>::type, float>);
  static_assert(std::is_same_v<mpic::host::ScalarOf<ScalarKind::kDouble>::type, double>);
}

}  // namespace
