// The host programs' command-line parser (mpic/cli/args.hpp).
#include "mpic/cli/args.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>

namespace mpic::cli {

ArgParser::Option& ArgParser::add(const char* name) {
  options_.emplace_back();
  options_.back().name = name;
  return options_.back();
}

ArgParser::Option* ArgParser::find(const std::string& name) {
  for (Option& o : options_) {
    if (o.name == name) return &o;
  }
  return nullptr;
}

ArgParser& ArgParser::help(std::initializer_list<const char*> names) {
  for (const char* n : names) help_.emplace_back(n);
  return *this;
}

ArgParser& ArgParser::flag(const char* name, bool* dst) {
  add(name).flag = dst;
  return *this;
}

ArgParser& ArgParser::integer(const char* name, int lo, int hi, int* dst) {
  const std::string message =
      std::string(name) + " wants an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got '";
  return value(name, [message, lo, hi, dst](const std::string& v) {
    const char* text = v.c_str();
    char* end = nullptr;
    errno = 0;
    const long x = std::strtol(text, &end, 10);
    if (errno != 0 || end == text || *end != '\0' || x < lo || x > hi) return message + v + "'";
    *dst = static_cast<int>(x);
    return std::string();
  });
}

ArgParser& ArgParser::number(const char* name, double lo, double hi, double* dst) {
  const std::string message =
      std::string(name) + " wants a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '";
  return value(name, [message, lo, hi, dst](const std::string& v) {
    const char* text = v.c_str();
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(text, &end);
    if (errno != 0 || end == text || *end != '\0' || !(x >= lo && x <= hi)) return message + v + "'";
    *dst = x;
    return std::string();
  });
}

ArgParser& ArgParser::text(const char* name, std::string* dst) {
  value(name, [dst](const std::string& v) {
    *dst = v;
    return std::string();
  });
  options_.back().empty_is_absent = true;
  return *this;
}

ArgParser& ArgParser::value(const char* name, Take take) {
  add(name).take = std::move(take);
  return *this;
}

ArgParser& ArgParser::required() {
  if (!options_.empty()) options_.back().required = true;
  return *this;
}

ArgParser& ArgParser::positional(Take take) {
  positional_ = std::move(take);
  return *this;
}

ArgParser& ArgParser::unknown(UnknownMessage message) {
  unknown_ = std::move(message);
  return *this;
}

bool ArgParser::given(const std::string& name) const {
  for (const Option& o : options_) {
    if (o.name == name) return o.given;
  }
  return false;
}

std::string ArgParser::word_list(const std::vector<std::string>& words) {
  std::string out;
  for (std::size_t i = 0; i < words.size(); ++i) {
    if (i > 0) out += i + 1 == words.size() ? " or " : ", ";
    out += words[i];
  }
  return out;
}

Parse ArgParser::fail(std::string message) {
  error_ = std::move(message);
  return Parse::kError;
}

Parse ArgParser::parse(int argc, const char* const* argv) {
  error_.clear();
  for (Option& o : options_) o.given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    for (const std::string& h : help_) {
      if (a == h) return Parse::kHelp;
    }
    const bool last = i + 1 >= argc;
    if (Option* o = find(a)) {
      if (o->flag != nullptr) {
        *o->flag = true;
        o->given = true;
        continue;
      }
      if (last) return fail(a + " needs a value");
      const std::string v = argv[++i];
      std::string why = o->take(v);
      if (!why.empty()) return fail(std::move(why));
      o->given = !(o->empty_is_absent && v.empty());
      continue;
    }
    if (positional_ && (a.empty() || a[0] != '-')) {
      std::string why = positional_(a);
      if (!why.empty()) return fail(std::move(why));
      continue;
    }
    return fail(unknown_ ? unknown_(a, last) : "unknown option '" + a + "'");
  }
  for (const Option& o : options_) {
    if (o.required && !o.given) return fail("missing " + o.name);
  }
  return Parse::kOk;
}

void print_error(const char* program, const std::string& error, const char* usage) {
  std::fprintf(stderr, "%s: %s\n%s", program, error.c_str(), usage);
}

}  // namespace mpic::cli
