#include "ptzmr/io/csv.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "ptzmr/io/atomic_file.h"
#include "ptzmr/util/error.h"

namespace ptzmr {
namespace {

std::string Trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return "";
  const auto end = s.find_last_not_of(" \t\r\n");
  std::string out = s.substr(begin, end - begin + 1);
  if (out.size() >= 2 && out.front() == '"' && out.back() == '"') out = out.substr(1, out.size() - 2);
  return out;
}

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == ',' && !quoted) {
      fields.push_back(Trim(field));
      field.clear();
    } else {
      field += c;
    }
  }
  fields.push_back(Trim(field));
  return fields;
}

}  // namespace

CsvTable CsvTable::Read(const std::filesystem::path& path) {
  RequireReadableFile(path, "CSV file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot open " + path.string());
  std::stringstream buffer;
  buffer << in.rdbuf();
  return Parse(buffer.str(), path.string());
}

CsvTable CsvTable::Parse(const std::string& text, const std::string& source_name) {
  CsvTable table;
  table.source_ = source_name;
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (Trim(line).empty()) continue;
    if (line.find('\0') != std::string::npos) throw Error(source_name + ": not a text CSV file");
    std::vector<std::string> fields = SplitFields(line);
    if (table.header_.empty()) {
      table.header_ = std::move(fields);
      continue;
    }
    if (fields.size() != table.header_.size()) {
      throw Error(source_name + ":" + std::to_string(line_number) + ": " + std::to_string(fields.size()) +
                  " fields, the header has " + std::to_string(table.header_.size()));
    }
    table.rows_.push_back(std::move(fields));
    table.lines_.push_back(line_number);
  }
  if (table.header_.empty()) throw Error(source_name + ": empty CSV file (no header)");
  return table;
}

bool CsvTable::HasColumn(const std::string& name) const {
  for (const auto& h : header_)
    if (h == name) return true;
  return false;
}

void CsvTable::RequireColumns(const std::vector<std::string>& names) const {
  for (const auto& name : names)
    if (!HasColumn(name)) throw Error(source_ + ": missing column '" + name + "'");
}

std::size_t CsvTable::ColumnIndex(const std::string& name) const {
  for (std::size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == name) return i;
  throw Error(source_ + ": missing column '" + name + "'");
}

const std::string& CsvTable::Text(std::size_t row, const std::string& column) const {
  return rows_.at(row)[ColumnIndex(column)];
}

std::optional<double> CsvTable::OptionalNumber(std::size_t row, const std::string& column) const {
  if (!HasColumn(column) || Text(row, column).empty()) return std::nullopt;
  return Number(row, column);
}

double CsvTable::Number(std::size_t row, const std::string& column) const {
  const std::string& s = Text(row, column);
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(value)) {
    throw Error(source_ + ":" + std::to_string(lines_[row]) + ": column '" + column + "' is not a number: '" +
                s + "'");
  }
  return value;
}

long long CsvTable::Integer(std::size_t row, const std::string& column) const {
  const std::string& s = Text(row, column);
  long long value = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) {
    throw Error(source_ + ":" + std::to_string(lines_[row]) + ": column '" + column +
                "' is not a whole number: '" + s + "'");
  }
  return value;
}

std::string FormatNumber(double value) {
  char buffer[64];
  const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return ec == std::errc() ? std::string(buffer, ptr) : std::string("nan");
}

CsvWriter::CsvWriter(const std::vector<std::string>& header) : columns_(header.size()) {
  for (std::size_t i = 0; i < header.size(); ++i) text_ += (i ? "," : "") + header[i];
  text_ += '\n';
}

CsvWriter& CsvWriter::Add(const std::string& text) {
  if (fields_in_row_++) text_ += ',';
  const bool quote = text.find(',') != std::string::npos;
  text_ += quote ? "\"" + text + "\"" : text;
  return *this;
}

CsvWriter& CsvWriter::Add(double number) { return Add(FormatNumber(number)); }
CsvWriter& CsvWriter::Add(long long number) { return Add(std::to_string(number)); }
CsvWriter& CsvWriter::AddEmpty() { return Add(std::string()); }

void CsvWriter::EndRow() {
  if (fields_in_row_ != columns_)
    throw Error("internal: CSV row with " + std::to_string(fields_in_row_) + " fields for " +
                std::to_string(columns_) + " columns");
  text_ += '\n';
  fields_in_row_ = 0;
}

void CsvWriter::Write(const std::filesystem::path& path) const { AtomicWriteText(path, text_); }

}  // namespace ptzmr
