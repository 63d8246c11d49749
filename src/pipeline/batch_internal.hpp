// Internal to the pipeline stage: the pieces batch.cpp, manifest.cpp and summary.cpp share.
#pragma once

#include <string>
#include <vector>

#include "kneeimu/pipeline.hpp"

namespace kneeimu::detail {

struct CsvRecord {
    std::size_t line = 0;  ///< line of the file where the record starts (1-based)
    std::vector<std::string> fields;
};
/// RFC 4180 records: quoted fields may hold the delimiter, "" and line breaks; CRLF and a UTF-8
/// BOM are accepted; blank lines and lines starting with '#' are skipped. Unquoted fields are
/// trimmed. The delimiter is ',' unless the first line has none and has ';' (or a tab).
std::vector<CsvRecord> parse_csv(std::string text, const std::string& path);

std::string summary_header();                      ///< summary_columns() as a CSV line
std::string summary_line(const SummaryRow& row);   ///< the row's values in that order
/// A trial's trial_summary.csv: the header and its row, with its fingerprint as a last column.
std::string trial_summary_text(const SummaryRow& row, const std::string& fingerprint);

/// The summary's values of one trial.
SummaryRow base_row(const BatchTrial& t);  ///< row, patient, visit, trial, files, calibration_from
void fill_calibration(SummaryRow& r, const Calibration& c);
void fill_recording(SummaryRow& r, const TrialStats& s);
void fill_gait(SummaryRow& r, const GaitSide& s);
/// Shortest text that reads back as the same double; empty for NaN/Inf (undetermined).
std::string num(double x);
std::string one_line(std::string s);  ///< line breaks as spaces

}  // namespace kneeimu::detail
