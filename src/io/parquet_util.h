#pragma once
// Internal helpers of gp_io over Arrow/Parquet C++ (not a public API). Every failure throws
// gp::UserError naming the file.

#include <arrow/api.h>
#include <arrow/io/interfaces.h>
#include <parquet/arrow/reader.h>
#include <parquet/arrow/writer.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace gp::io::detail {

// An opened Parquet file.
class ParquetFile {
 public:
  explicit ParquetFile(const std::filesystem::path& path);
  const std::filesystem::path& path() const { return path_; }
  std::shared_ptr<arrow::Schema> schema() const { return schema_; }
  int num_row_groups() const;
  std::int64_t row_group_rows(int i) const;
  std::int64_t num_rows() const;
  // Reads the given top-level columns (all when empty) of the given row groups (all when empty).
  std::shared_ptr<arrow::Table> read(const std::vector<std::string>& columns = {},
                                     const std::vector<int>& row_groups = {}) const;

 private:
  std::filesystem::path path_;
  std::unique_ptr<parquet::arrow::FileReader> reader_;
  std::shared_ptr<arrow::Schema> schema_;
};

// Appends rows [0, n) of a numeric column as doubles, `dim` values per row. Accepts scalar
// numeric/bool columns (dim 1) and list / large_list / fixed_size_list of numeric or bool; list
// rows must hold exactly `dim` values. `what` names the file and column for errors. Nulls -> NaN.
void append_numeric(const arrow::ChunkedArray& column, std::int64_t dim, const std::string& what,
                    std::vector<double>& out);

// Row `row` of a column of numbers, bools or (nested) lists of them as JSON (lists become
// arrays, nulls null). UserError naming `what` for other types.
nlohmann::json json_of(const arrow::ChunkedArray& column, std::int64_t row, const std::string& what);

// Strings of a string / large_string column.
std::vector<std::string> strings_of(const arrow::ChunkedArray& column, const std::string& what);
// Lists of strings (list<string> or large_list<string>) per row.
std::vector<std::vector<std::string>> string_lists_of(const arrow::ChunkedArray& column,
                                                      const std::string& what);

// Writes `table` to `path` (snappy, dictionary, Arrow schema stored), one row group per
// `rows_per_group` rows.
void write_table(const std::filesystem::path& path, const arrow::Table& table, std::int64_t rows_per_group);

// Streams tables into one Parquet file, one row group per write() (LeRobot's recording writer).
class ParquetStreamWriter {
 public:
  ParquetStreamWriter(const std::filesystem::path& path, std::shared_ptr<arrow::Schema> schema);
  ~ParquetStreamWriter();
  void write(const arrow::Table& table);
  void close();

 private:
  std::filesystem::path path_;
  std::shared_ptr<arrow::io::OutputStream> sink_;
  std::unique_ptr<parquet::arrow::FileWriter> writer_;
};

// Throws UserError("<what>: <status message>") when !status.ok().
void check(const arrow::Status& status, const std::string& what);
template <class T>
T check(arrow::Result<T> result, const std::string& what) {
  check(result.status(), what);
  return std::move(result).ValueUnsafe();
}

}  // namespace gp::io::detail
