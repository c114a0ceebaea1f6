// Small CSV tables with a header row, as the data sets of CONVENTIONS §3 use them. Errors name the
// file, the line and the column, so a user can fix the file.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ptzmr {

class CsvTable {
 public:
  // Reads a comma-separated file with a header; blank lines are skipped, fields are trimmed; double
  // quotes around a field are removed. Throws Error if the file cannot be read or is empty.
  static CsvTable Read(const std::filesystem::path& path);
  static CsvTable Parse(const std::string& text, const std::string& source_name);

  // Throws Error naming the file unless every listed column is in the header.
  void RequireColumns(const std::vector<std::string>& names) const;
  bool HasColumn(const std::string& name) const;
  std::size_t rows() const { return rows_.size(); }
  const std::vector<std::string>& header() const { return header_; }

  // Field access by row and column name. Number getters throw Error naming file:line and column if the
  // field is not a finite number; Optional* return nullopt for an empty field (or a missing column).
  const std::string& Text(std::size_t row, const std::string& column) const;
  double Number(std::size_t row, const std::string& column) const;
  long long Integer(std::size_t row, const std::string& column) const;
  std::optional<double> OptionalNumber(std::size_t row, const std::string& column) const;

  const std::string& source() const { return source_; }
  int line_of_row(std::size_t row) const { return lines_[row]; }

 private:
  std::size_t ColumnIndex(const std::string& name) const;

  std::string source_;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<int> lines_;
};

// Builds CSV text. Numbers are written with up to 17 significant digits (round trip exact).
class CsvWriter {
 public:
  explicit CsvWriter(const std::vector<std::string>& header);
  CsvWriter& Add(const std::string& text);
  CsvWriter& Add(double number);
  CsvWriter& Add(long long number);
  CsvWriter& Add(int number) { return Add(static_cast<long long>(number)); }
  CsvWriter& AddEmpty();
  void EndRow();  // throws if the row has another number of fields than the header
  const std::string& text() const { return text_; }
  // Writes atomically (CONVENTIONS §5).
  void Write(const std::filesystem::path& path) const;

 private:
  std::size_t columns_;
  std::size_t fields_in_row_ = 0;
  std::string text_;
};

// Formats a double with the shortest representation that reads back exactly.
std::string FormatNumber(double value);

}  // namespace ptzmr
