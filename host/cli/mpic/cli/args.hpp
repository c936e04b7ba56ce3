// The command-line parser of the host programs (mpic_plant, mpic_firmware_node, mpic_hil):
// options bound to the program's variables, typed (an integer or a number within a range, one
// of a set of words, text, or a value the program checks itself), flags, help flags, required
// options and positional arguments. Every error is one sentence that names the option and
// quotes what it got, e.g. "--joints wants an integer in 2..6, got 'x'".
//
// Rules: arguments are read left to right and the first error ends the parse. An option's
// value is always the next argument, whatever it looks like ("--lcm-url --mode" gives
// --lcm-url the value "--mode"); a value option that is the last argument is
// "NAME needs a value". A help flag ends the parse at once with Parse::kHelp (the arguments
// before it were taken, the ones after it are not looked at). After the last argument the
// required options are checked in the order they were declared ("missing NAME").
#pragma once

#include <functional>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

namespace mpic::cli {

/// The outcome of ArgParser::parse().
enum class Parse {
  kOk,     ///< every argument taken, the required options given
  kHelp,   ///< a help flag: print the usage text, exit 0
  kError,  ///< error() says what is wrong
};

class ArgParser {
 public:
  /// Checks and stores an option's value (or a positional argument): "" if it was taken,
  /// else the error message.
  using Take = std::function<std::string(const std::string& value)>;
  /// The error for an argument that is neither a declared option nor a positional one;
  /// last: no argument follows it.
  using UnknownMessage = std::function<std::string(const std::string& arg, bool last)>;

  /// Names that ask for the usage text (e.g. {"-h", "--help"}).
  ArgParser& help(std::initializer_list<const char*> names);
  /// A flag without a value: sets *dst = true.
  ArgParser& flag(const char* name, bool* dst);
  /// A base-10 integer in lo..hi, the whole argument (strtol: leading blanks and a sign are
  /// accepted): "NAME wants an integer in LO..HI, got 'V'".
  ArgParser& integer(const char* name, int lo, int hi, int* dst);
  /// A number in [lo, hi], the whole argument (strtod; NaN and out-of-range values are
  /// errors): "NAME wants a number in [LO, HI], got 'V'" (LO, HI printed with std::to_string).
  ArgParser& number(const char* name, double lo, double hi, double* dst);
  /// One of words, stored as its value: "NAME wants A, B or C, got 'V'".
  template <typename T>
  ArgParser& choice(const char* name, std::vector<std::pair<std::string, T>> words, T* dst);
  /// Any text. An empty text counts as not given (for required()).
  ArgParser& text(const char* name, std::string* dst);
  /// A value checked and stored by take (the program's own type or message).
  ArgParser& value(const char* name, Take take);
  /// The option declared last must be given: "missing NAME" otherwise.
  ArgParser& required();
  /// Arguments that do not start with '-' (or are empty) go to take; without a positional
  /// handler they are unknown arguments.
  ArgParser& positional(Take take);
  /// The message for unknown arguments; default "unknown option 'ARG'".
  ArgParser& unknown(UnknownMessage message);

  /// Parses argv[1 .. argc-1] into the bound variables.
  Parse parse(int argc, const char* const* argv);
  /// The error of the last parse() that returned Parse::kError.
  const std::string& error() const { return error_; }
  /// Whether the last parse() took option name (a text option: with a non-empty value).
  bool given(const std::string& name) const;

  /// "A, B or C" (the words of a choice message).
  static std::string word_list(const std::vector<std::string>& words);

 private:
  struct Option {
    std::string name;
    bool* flag = nullptr;  ///< a flag's variable (no value)
    Take take;             ///< a value option's
    bool empty_is_absent = false;
    bool required = false;
    bool given = false;
  };
  Option& add(const char* name);
  Option* find(const std::string& name);
  Parse fail(std::string message);

  std::vector<std::string> help_;
  std::vector<Option> options_;
  Take positional_;
  UnknownMessage unknown_;
  std::string error_;
};

template <typename T>
ArgParser& ArgParser::choice(const char* name, std::vector<std::pair<std::string, T>> words, T* dst) {
  std::vector<std::string> names;
  for (const auto& w : words) names.push_back(w.first);
  std::string message = std::string(name) + " wants " + word_list(names) + ", got '";
  return value(name, [words = std::move(words), message = std::move(message), dst](const std::string& v) {
    for (const auto& w : words) {
      if (w.first == v) {
        *dst = w.second;
        return std::string();
      }
    }
    return message + v + "'";
  });
}

/// Prints "PROGRAM: ERROR" and the usage text on stderr (a command-line error of the host
/// programs; they exit 2 after it).
void print_error(const char* program, const std::string& error, const char* usage);

}  // namespace mpic::cli
