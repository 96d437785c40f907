"""Numeric CSV files with named columns: read with messages that name row, column and value,
written so that an interrupted run never leaves a half-written file under the final name.

The format every CSV input of ``spm`` shares: a header row naming the columns in any order,
then one row of numbers per sample; blank lines and lines starting with ``#`` are skipped;
errors name rows by their 1-based line number in the file. Both directions work in chunks
(memory in proportion to the table, not to the text) and stop at ``MAX_ROWS`` rows.
"""

from pc_host.csv_table._read import (
    MAX_ROWS,
    CsvError,
    CsvSchema,
    CsvTable,
    read_csv_file,
    read_csv_text,
)
from pc_host.csv_table._write import check_output_path, write_csv_file

__all__ = ["MAX_ROWS", "CsvError", "CsvSchema", "CsvTable", "read_csv_file", "read_csv_text",
           "check_output_path", "write_csv_file"]
