# `snakemake --report report.html`: every output marked report(...) with its caption from
# workflow/report/*.rst; this page is the report's front matter.


report: "../report/workflow.rst"
