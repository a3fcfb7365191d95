"""Run the Python snippets of docs/analysis.md against a results directory and check what they
computed. The snippets read `results/ci_coefficient_error`; they run in a scratch directory
where that path points to RESULTS_DIR. Exit status 1 on any failure.

Usage: python3 analysis/run_doc_snippets.py docs/analysis.md RESULTS_DIR
"""

import os
import re
import sys
import tempfile


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: run_doc_snippets.py DOC RESULTS_DIR")
    doc, results = sys.argv[1], os.path.abspath(sys.argv[2])
    blocks = re.findall(r"```python\n(.*?)```", open(doc, encoding="utf-8").read(), re.S)
    if len(blocks) < 2:
        sys.exit(f"{doc}: expected the polars and pyarrow snippets, found {len(blocks)} blocks")
    scratch = tempfile.mkdtemp(prefix="reentry-doc-")
    os.makedirs(os.path.join(scratch, "results"))
    os.symlink(results, os.path.join(scratch, "results", "ci_coefficient_error"))
    os.chdir(scratch)
    ns = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"{doc} python block {i + 1}", "exec"), ns)

    import polars as pl

    everything = pl.read_parquet(os.path.join(results, "part-*.parquet"))
    n = everything.height
    misses, by_drag = ns["misses"], ns["by_drag"]
    if misses.height != everything.filter(~pl.col("success")).height:
        sys.exit(f"misses: {misses.height} rows, the dataset has a different count")
    errs = misses["final_position_error_m"].drop_nulls().to_list()
    if errs != sorted(errs, reverse=True):
        sys.exit("misses are not sorted worst first")
    if by_drag["runs"].sum() != n:
        sys.exit(f"by_drag counts {by_drag['runs'].sum()} runs of {n}")
    rate = (by_drag["success_rate"] * by_drag["runs"]).sum()
    if abs(rate - everything["success"].sum()) > 1e-9:
        sys.exit("by_drag success rates do not add up to the successes")
    if ns["table"].num_rows != n or "name =" not in ns["campaign_text"]:
        sys.exit("the pyarrow snippet did not read every run and the campaign text")
    print(f"run_doc_snippets: {len(blocks)} Python snippets ran on {n} runs; results checked")


if __name__ == "__main__":
    main()
