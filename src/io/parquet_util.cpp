#include "io/parquet_util.h"

#include <arrow/io/file.h>
#include <parquet/arrow/schema.h>
#include <parquet/arrow/writer.h>
#include <parquet/exception.h>
#include <parquet/file_reader.h>
#include <parquet/properties.h>

#include <cmath>
#include <limits>
#include <system_error>

#include "core/error.h"

namespace gp::io::detail {

void check(const arrow::Status& status, const std::string& what) {
  if (!status.ok()) throw UserError(what + ": " + status.message());
}

namespace {

void collect_leaves(const parquet::arrow::SchemaField& field, std::vector<int>& out) {
  if (field.children.empty()) {
    out.push_back(field.column_index);
    return;
  }
  for (const auto& child : field.children) collect_leaves(child, out);
}

template <class ArrayT>
void append_typed(const arrow::Array& a, std::int64_t start, std::int64_t n, std::vector<double>& out) {
  const auto& typed = static_cast<const ArrayT&>(a);
  for (std::int64_t i = start; i < start + n; ++i) {
    out.push_back(typed.IsNull(i) ? std::numeric_limits<double>::quiet_NaN()
                                  : static_cast<double>(typed.Value(i)));
  }
}

void append_values(const arrow::Array& a, std::int64_t start, std::int64_t n, const std::string& what,
                   std::vector<double>& out) {
  switch (a.type_id()) {
    case arrow::Type::FLOAT:
      return append_typed<arrow::FloatArray>(a, start, n, out);
    case arrow::Type::DOUBLE:
      return append_typed<arrow::DoubleArray>(a, start, n, out);
    case arrow::Type::INT8:
      return append_typed<arrow::Int8Array>(a, start, n, out);
    case arrow::Type::INT16:
      return append_typed<arrow::Int16Array>(a, start, n, out);
    case arrow::Type::INT32:
      return append_typed<arrow::Int32Array>(a, start, n, out);
    case arrow::Type::INT64:
      return append_typed<arrow::Int64Array>(a, start, n, out);
    case arrow::Type::UINT8:
      return append_typed<arrow::UInt8Array>(a, start, n, out);
    case arrow::Type::UINT16:
      return append_typed<arrow::UInt16Array>(a, start, n, out);
    case arrow::Type::UINT32:
      return append_typed<arrow::UInt32Array>(a, start, n, out);
    case arrow::Type::UINT64:
      return append_typed<arrow::UInt64Array>(a, start, n, out);
    case arrow::Type::BOOL:
      return append_typed<arrow::BooleanArray>(a, start, n, out);
    default:
      throw UserError(what + ": expected numeric or bool values, got " + a.type()->ToString());
  }
}

template <class ListT>
void append_list(const arrow::Array& a, std::int64_t dim, const std::string& what, std::vector<double>& out) {
  const auto& list = static_cast<const ListT&>(a);
  const arrow::Array& values = *list.values();
  for (std::int64_t i = 0; i < list.length(); ++i) {
    if (list.IsNull(i)) {
      out.insert(out.end(), dim, std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    const std::int64_t off = list.value_offset(i), len = list.value_length(i);
    if (len != dim) {
      throw UserError(what + ": row " + std::to_string(i) + " has " + std::to_string(len) +
                      " values but info.json shape says " + std::to_string(dim));
    }
    if (off < 0 || off + len > values.length()) throw UserError(what + ": list offsets out of range");
    append_values(values, off, len, what, out);
  }
}

}  // namespace

ParquetFile::ParquetFile(const std::filesystem::path& path) : path_(path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw UserError(path.string() + ": parquet file not found");
  const std::string what = path.string();
  try {
    auto file = check(arrow::io::ReadableFile::Open(path.string()), what);
    reader_ = check(parquet::arrow::OpenFile(file, arrow::default_memory_pool()),
                    what + ": not a valid parquet file");
    check(reader_->GetSchema(&schema_), what + ": bad parquet schema");
  } catch (const parquet::ParquetException& e) {
    throw UserError(what + ": not a valid parquet file: " + e.what());
  }
}

int ParquetFile::num_row_groups() const { return reader_->num_row_groups(); }
std::int64_t ParquetFile::row_group_rows(int i) const {
  return reader_->parquet_reader()->metadata()->RowGroup(i)->num_rows();
}
std::int64_t ParquetFile::num_rows() const { return reader_->parquet_reader()->metadata()->num_rows(); }

std::shared_ptr<arrow::Table> ParquetFile::read(const std::vector<std::string>& columns,
                                                const std::vector<int>& row_groups) const {
  const std::string what = path_.string();
  try {
    std::vector<int> leaves;
    if (columns.empty()) {
      for (const auto& f : reader_->manifest().schema_fields) collect_leaves(f, leaves);
    } else {
      for (const auto& name : columns) {
        int idx = schema_->GetFieldIndex(name);
        if (idx < 0) throw UserError(what + ": column '" + name + "' missing");
        collect_leaves(reader_->manifest().schema_fields[idx], leaves);
      }
    }
    std::vector<int> groups = row_groups;
    if (groups.empty()) {
      for (int i = 0; i < num_row_groups(); ++i) groups.push_back(i);
    }
    std::shared_ptr<arrow::Table> table;
    check(reader_->ReadRowGroups(groups, leaves, &table), what + ": cannot read parquet data");
    check(table->ValidateFull(), what + ": invalid parquet data");
    return table;
  } catch (const parquet::ParquetException& e) {
    throw UserError(what + ": cannot read parquet data: " + e.what());
  }
}

void append_numeric(const arrow::ChunkedArray& column, std::int64_t dim, const std::string& what,
                    std::vector<double>& out) {
  for (const auto& chunk : column.chunks()) {
    switch (chunk->type_id()) {
      case arrow::Type::LIST:
        append_list<arrow::ListArray>(*chunk, dim, what, out);
        break;
      case arrow::Type::LARGE_LIST:
        append_list<arrow::LargeListArray>(*chunk, dim, what, out);
        break;
      case arrow::Type::FIXED_SIZE_LIST: {
        const auto& fsl = static_cast<const arrow::FixedSizeListArray&>(*chunk);
        if (fsl.value_length() != dim) {
          throw UserError(what + ": column has " + std::to_string(fsl.value_length()) +
                          " values per row but info.json shape says " + std::to_string(dim));
        }
        append_list<arrow::FixedSizeListArray>(*chunk, dim, what, out);
        break;
      }
      default:
        if (dim != 1) {
          throw UserError(what + ": scalar column but info.json shape says " + std::to_string(dim) +
                          " values");
        }
        append_values(*chunk, 0, chunk->length(), what, out);
    }
  }
}

std::vector<std::string> strings_of(const arrow::ChunkedArray& column, const std::string& what) {
  std::vector<std::string> out;
  for (const auto& chunk : column.chunks()) {
    if (chunk->type_id() == arrow::Type::STRING) {
      const auto& s = static_cast<const arrow::StringArray&>(*chunk);
      for (std::int64_t i = 0; i < s.length(); ++i) out.emplace_back(s.GetView(i));
    } else if (chunk->type_id() == arrow::Type::LARGE_STRING) {
      const auto& s = static_cast<const arrow::LargeStringArray&>(*chunk);
      for (std::int64_t i = 0; i < s.length(); ++i) out.emplace_back(s.GetView(i));
    } else {
      throw UserError(what + ": expected strings, got " + chunk->type()->ToString());
    }
  }
  return out;
}

namespace {
nlohmann::json json_of_array(const arrow::Array& a, std::int64_t i, const std::string& what) {
  if (a.IsNull(i)) return nullptr;
  switch (a.type_id()) {
    case arrow::Type::BOOL:
      return static_cast<const arrow::BooleanArray&>(a).Value(i);
    case arrow::Type::FLOAT:
      return static_cast<double>(static_cast<const arrow::FloatArray&>(a).Value(i));
    case arrow::Type::DOUBLE:
      return static_cast<const arrow::DoubleArray&>(a).Value(i);
    case arrow::Type::INT8:
      return static_cast<std::int64_t>(static_cast<const arrow::Int8Array&>(a).Value(i));
    case arrow::Type::INT16:
      return static_cast<std::int64_t>(static_cast<const arrow::Int16Array&>(a).Value(i));
    case arrow::Type::INT32:
      return static_cast<std::int64_t>(static_cast<const arrow::Int32Array&>(a).Value(i));
    case arrow::Type::INT64:
      return static_cast<const arrow::Int64Array&>(a).Value(i);
    case arrow::Type::UINT8:
      return static_cast<std::int64_t>(static_cast<const arrow::UInt8Array&>(a).Value(i));
    case arrow::Type::UINT16:
      return static_cast<std::int64_t>(static_cast<const arrow::UInt16Array&>(a).Value(i));
    case arrow::Type::UINT32:
      return static_cast<std::int64_t>(static_cast<const arrow::UInt32Array&>(a).Value(i));
    case arrow::Type::UINT64:
      return static_cast<std::int64_t>(static_cast<const arrow::UInt64Array&>(a).Value(i));
    case arrow::Type::LIST: {
      const auto& l = static_cast<const arrow::ListArray&>(a);
      nlohmann::json out = nlohmann::json::array();
      for (std::int64_t k = l.value_offset(i); k < l.value_offset(i) + l.value_length(i); ++k)
        out.push_back(json_of_array(*l.values(), k, what));
      return out;
    }
    case arrow::Type::LARGE_LIST: {
      const auto& l = static_cast<const arrow::LargeListArray&>(a);
      nlohmann::json out = nlohmann::json::array();
      for (std::int64_t k = l.value_offset(i); k < l.value_offset(i) + l.value_length(i); ++k)
        out.push_back(json_of_array(*l.values(), k, what));
      return out;
    }
    case arrow::Type::FIXED_SIZE_LIST: {
      const auto& l = static_cast<const arrow::FixedSizeListArray&>(a);
      nlohmann::json out = nlohmann::json::array();
      for (std::int64_t k = l.value_offset(i); k < l.value_offset(i) + l.value_length(i); ++k)
        out.push_back(json_of_array(*l.values(), k, what));
      return out;
    }
    default:
      throw UserError(what + ": unsupported type " + a.type()->ToString());
  }
}
}  // namespace

nlohmann::json json_of(const arrow::ChunkedArray& column, std::int64_t row, const std::string& what) {
  for (const auto& chunk : column.chunks()) {
    if (row < chunk->length()) return json_of_array(*chunk, row, what);
    row -= chunk->length();
  }
  throw UserError(what + ": row out of range");
}

std::vector<std::vector<std::string>> string_lists_of(const arrow::ChunkedArray& column,
                                                      const std::string& what) {
  std::vector<std::vector<std::string>> out;
  for (const auto& chunk : column.chunks()) {
    std::shared_ptr<arrow::Array> values;
    auto rows = [&](auto& list) {
      auto child = std::make_shared<arrow::ChunkedArray>(list.values());
      std::vector<std::string> all = strings_of(*child, what);
      for (std::int64_t i = 0; i < list.length(); ++i) {
        const std::int64_t off = list.value_offset(i), len = list.value_length(i);
        if (off < 0 || off + len > static_cast<std::int64_t>(all.size()))
          throw UserError(what + ": bad list offsets");
        out.emplace_back(all.begin() + off, all.begin() + off + len);
      }
    };
    if (chunk->type_id() == arrow::Type::LIST) {
      rows(static_cast<const arrow::ListArray&>(*chunk));
    } else if (chunk->type_id() == arrow::Type::LARGE_LIST) {
      rows(static_cast<const arrow::LargeListArray&>(*chunk));
    } else {
      throw UserError(what + ": expected a list of strings, got " + chunk->type()->ToString());
    }
  }
  return out;
}

namespace {
std::shared_ptr<parquet::WriterProperties> writer_properties() {
  return parquet::WriterProperties::Builder()
      .compression(parquet::Compression::SNAPPY)
      ->enable_dictionary()
      ->build();
}
}  // namespace

ParquetStreamWriter::ParquetStreamWriter(const std::filesystem::path& path,
                                         std::shared_ptr<arrow::Schema> schema)
    : path_(path) {
  const std::string what = path.string();
  sink_ = check(arrow::io::FileOutputStream::Open(path.string()), what + ": cannot create");
  auto arrow_props = parquet::ArrowWriterProperties::Builder().store_schema()->build();
  writer_ = check(parquet::arrow::FileWriter::Open(*schema, arrow::default_memory_pool(), sink_,
                                                   writer_properties(), arrow_props),
                  what + ": cannot write parquet");
}

ParquetStreamWriter::~ParquetStreamWriter() {
  if (writer_) {
    (void)writer_->Close();
    (void)sink_->Close();
  }
}

void ParquetStreamWriter::write(const arrow::Table& table) {
  check(writer_->WriteTable(table, std::max<std::int64_t>(table.num_rows(), 1)),
        path_.string() + ": cannot write parquet");
}

void ParquetStreamWriter::close() {
  if (!writer_) return;
  check(writer_->Close(), path_.string() + ": cannot write parquet");
  check(sink_->Close(), path_.string() + ": cannot close");
  writer_.reset();
}

void write_table(const std::filesystem::path& path, const arrow::Table& table, std::int64_t rows_per_group) {
  const std::string what = path.string();
  auto sink = check(arrow::io::FileOutputStream::Open(path.string()), what + ": cannot create");
  auto props = parquet::WriterProperties::Builder()
                   .compression(parquet::Compression::SNAPPY)
                   ->enable_dictionary()
                   ->build();
  auto arrow_props = parquet::ArrowWriterProperties::Builder().store_schema()->build();
  auto writer = check(parquet::arrow::FileWriter::Open(*table.schema(), arrow::default_memory_pool(), sink,
                                                       props, arrow_props),
                      what + ": cannot write parquet");
  check(writer->WriteTable(table, std::max<std::int64_t>(rows_per_group, 1)),
        what + ": cannot write parquet");
  check(writer->Close(), what + ": cannot write parquet");
  check(sink->Close(), what + ": cannot close");
}

}  // namespace gp::io::detail
