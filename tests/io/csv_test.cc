#include "ptzmr/io/csv.h"

#include <gtest/gtest.h>

#include "ptzmr/util/error.h"

namespace ptzmr {
namespace {

TEST(Csv, ParsesHeaderAndFields) {
  const CsvTable t = CsvTable::Parse("a, b ,c\n1,2.5,\n\n-3,4e2,\"x,y\"\n", "t.csv");
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_EQ(t.Integer(0, "a"), 1);
  EXPECT_DOUBLE_EQ(t.Number(0, "b"), 2.5);
  EXPECT_FALSE(t.OptionalNumber(0, "c").has_value());
  EXPECT_DOUBLE_EQ(t.Number(1, "b"), 400.0);
  EXPECT_EQ(t.Text(1, "c"), "x,y");
  EXPECT_EQ(t.line_of_row(1), 4);
}

TEST(Csv, ErrorsNameFileLineAndColumn) {
  const CsvTable t = CsvTable::Parse("a,b\n1,abc\n", "bad.csv");
  try {
    t.Number(0, "b");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "bad.csv:2: column 'b' is not a number: 'abc'");
  }
  EXPECT_THROW(t.RequireColumns({"a", "z"}), Error);
  EXPECT_THROW(CsvTable::Parse("a,b\n1\n", "short.csv"), Error);
  EXPECT_THROW(CsvTable::Parse("", "empty.csv"), Error);
  EXPECT_THROW(CsvTable::Parse("a\nnan\n", "nan.csv").Number(0, "a"), Error);
  EXPECT_THROW(CsvTable::Parse("a\n1.5\n", "int.csv").Integer(0, "a"), Error);
  EXPECT_THROW(CsvTable::Read("/nonexistent/file.csv"), Error);
}

TEST(Csv, WriterRoundTripsNumbersExactly) {
  CsvWriter w({"x", "y"});
  w.Add(0.1 + 0.2).Add(1e-300);
  w.EndRow();
  const CsvTable t = CsvTable::Parse(w.text(), "mem");
  EXPECT_EQ(t.Number(0, "x"), 0.1 + 0.2);
  EXPECT_EQ(t.Number(0, "y"), 1e-300);
  w.Add(1.0);
  EXPECT_THROW(w.EndRow(), Error);
}

}  // namespace
}  // namespace ptzmr
