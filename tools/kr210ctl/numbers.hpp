#pragma once
/// One grammar and one set of range checks for every number on the kr210ctl command line.
///
/// CLI11 reads numbers with strtod/strtoll, which take "nan", "inf", "0x10", "1e999" and read
/// "010" as octal 8; a CLI11 range check then lets NaN through (every comparison with NaN is
/// false). Every numeric option of every subcommand therefore goes through a validator from
/// here: a plain decimal number (JSON's grammar plus a leading '+' or '.'), finite, within the
/// option's range. A bad value is a usage error (exit 2) whose message names the option (CLI11
/// prefixes it), the value and the allowed range. The validator rewrites the text to a canonical
/// form that CLI11's own conversion reads back exactly.
/// Command-line code only: allocates, and the validators throw nothing (they return a message).

#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

namespace kr210::cli {

/// Why `text` is not a plain decimal number, or empty if it is one. Accepted:
/// [+-] (0 | [1-9][0-9]* | [0-9]*.[0-9]+ | [1-9][0-9]*.) [(e|E) [+-] [0-9]+]. Rejected: empty,
/// spaces, hex, "nan", "inf", leading zeros ("010": octal to strtol) and trailing characters.
inline std::string decimal_grammar_error(std::string_view text, bool integer) {
  if (text.empty()) {
    return "empty";
  }
  std::size_t i = 0;
  if (text[i] == '+' || text[i] == '-') {
    ++i;
  }
  const std::size_t int_start = i;
  while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
    ++i;
  }
  const std::size_t int_digits = i - int_start;
  if (int_digits > 1 && text[int_start] == '0') {
    return "a leading zero is not accepted (C reads it as octal)";
  }
  std::size_t frac_digits = 0;
  if (!integer && i < text.size() && text[i] == '.') {
    ++i;
    const std::size_t frac_start = i;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
      ++i;
    }
    frac_digits = i - frac_start;
  }
  if (int_digits + frac_digits == 0) {
    return "not a number";
  }
  if (!integer && i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) {
      ++i;
    }
    const std::size_t exp_start = i;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
      ++i;
    }
    if (i == exp_start) {
      return "not a number (an exponent without digits)";
    }
  }
  if (i != text.size()) {
    return integer ? "not a whole decimal number" : "not a decimal number";
  }
  return {};
}

/// The value of a plain decimal number (see decimal_grammar_error), or nullopt with `why` set.
/// Out of double range ("1e999") is an error, never inf.
inline std::optional<double> parse_real(std::string_view text, std::string& why) {
  why = decimal_grammar_error(text, false);
  if (!why.empty()) {
    return std::nullopt;
  }
  if (text.front() == '+') {
    text.remove_prefix(1);
  }
  double value = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec == std::errc::result_out_of_range || (ec == std::errc() && !std::isfinite(value))) {
    why = "out of the range of a double";
    return std::nullopt;
  }
  if (ec != std::errc() || end != text.data() + text.size()) {
    why = "not a decimal number";
    return std::nullopt;
  }
  return value;
}

inline std::optional<long long> parse_integer(std::string_view text, std::string& why) {
  why = decimal_grammar_error(text, true);
  if (!why.empty()) {
    return std::nullopt;
  }
  if (text.front() == '+') {
    text.remove_prefix(1);
  }
  long long value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size()) {
    why = "out of range";
    return std::nullopt;
  }
  return value;
}

/// "%g" of a bound, "[lo, hi] unit".
inline std::string range_text(double lo, double hi, const std::string& unit) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "[%.10g, %.10g]%s%s", lo, hi, unit.empty() ? "" : " ",
                unit.c_str());
  return buffer;
}

/// A validator for a real number in [lo, hi] `unit`. `hint(value)` may return an extra sentence
/// for a value outside the range (e.g. "it looks like a fraction").
inline CLI::Validator real_in(double lo, double hi, const std::string& unit,
                              std::function<std::string(double)> hint = {}) {
  const std::string range = range_text(lo, hi, unit);
  return CLI::Validator(
      [lo, hi, range, hint](std::string& text) -> std::string {
        std::string why;
        const std::optional<double> value = parse_real(text, why);
        if (!value) {
          return "'" + text + "': " + why + "; expected a decimal number in " + range;
        }
        if (!(*value >= lo && *value <= hi)) {
          std::string message = text + " is outside the allowed range " + range;
          if (hint) {
            const std::string extra = hint(*value);
            if (!extra.empty()) {
              message += ": " + extra;
            }
          }
          return message;
        }
        char canonical[40];
        std::snprintf(canonical, sizeof canonical, "%.17g", *value);
        text = canonical;
        return {};
      },
      "in " + range, "REAL");
}

/// A validator for a whole number in [lo, hi] `unit`.
inline CLI::Validator integer_in(long long lo, long long hi, const std::string& unit = {}) {
  const std::string range =
      "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]" + (unit.empty() ? "" : " " + unit);
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        std::string why;
        const std::optional<long long> value = parse_integer(text, why);
        if (!value) {
          return "'" + text + "': " + why + "; expected a whole number in " + range;
        }
        if (*value < lo || *value > hi) {
          return text + " is outside the allowed range " + range;
        }
        text = std::to_string(*value);
        return {};
      },
      "in " + range, "INT");
}

/// Joint values and angles: any finite number up to 1e6 in magnitude (the joint limits, known
/// only once the robot file is read, are checked by check_joint_limits).
inline CLI::Validator joint_value() {
  CLI::Validator v = real_in(-1e6, 1e6, "");
  v.description("");  // the real bounds are the joint limits: keep --help free of this one
  return v;
}

/// Positions [m]: finite, at most 1e6 in magnitude (check_position names a unit mistake).
inline CLI::Validator position_value() {
  CLI::Validator v = real_in(-1e6, 1e6, "m");
  v.description("");
  return v;
}

/// The speed override [%]: 1 to 100, as on a real teach pendant (its lowest step is 1 %). A value
/// in [0.01, 1) is most likely a fraction: the message says so and gives the percent to write.
inline constexpr double kMinSpeedPercent = 1.0;
inline constexpr double kMaxSpeedPercent = 100.0;
inline CLI::Validator speed_percent() {
  return real_in(kMinSpeedPercent, kMaxSpeedPercent, "%", [](double value) -> std::string {
    if (value >= 0.01 && value < kMinSpeedPercent) {
      char buffer[160];
      std::snprintf(buffer, sizeof buffer,
                    "the speed override is in percent, and %g looks like a fraction (for %g %% "
                    "write --speed %g)",
                    value, 100.0 * value, 100.0 * value);
      return buffer;
    }
    return {};
  });
}

}  // namespace kr210::cli
