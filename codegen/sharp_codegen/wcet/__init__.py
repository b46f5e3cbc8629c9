"""Measurement-based timing evidence from sharp_wcet CSVs (docs/wcet.md).

One concept per module: `runs` reads a CSV into a `Run`, `synthetic` writes
realistic synthetic CSVs (for tests and the sample report), `iid` tests the
step series for independence and identical distribution, `tail` fits the
extreme-value tail and derives the pWCET, `plots` draws the exceedance plots,
`report` writes report.md, `cli` is codegen/sharp-wcet-report.
"""
