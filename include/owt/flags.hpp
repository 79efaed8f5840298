#pragma once
/// Parsing of command-line values with one-line messages that say what was wrong: "not a number"
/// is not "out of range", and numbers are printed short (%g), never as 300 digits.
#include <array>
#include <optional>
#include <string>

namespace owt {

/// A number as a short text: "%g" with up to 6 significant digits ("1e+308", "0.05").
std::string short_number(double v);

/// `--aoi xmin,ymin,xmax,ymax` (commas and/or spaces); empty text = no crop. Throws UsageError
/// for anything else: not four numbers, trailing text, non-finite values, xmin >= xmax or
/// ymin >= ymax.
std::optional<std::array<double, 4>> parse_aoi(const std::string& text);

/// A floating-point flag value within [lo, hi]. Throws UsageError "<flag> '<text>': not a number"
/// or "<flag> '<text>': out of range, expected <lo> to <hi>" (numbers short); with an empty
/// `flag` the message starts at the quoted text.
double parse_number_flag(const std::string& flag, const std::string& text, double lo, double hi);

/// An integer flag value within [lo, hi], same messages.
int parse_int_flag(const std::string& flag, const std::string& text, int lo, int hi);

}  // namespace owt
