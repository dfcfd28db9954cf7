"""The HTML report of a run: `build_report(scan_root, result_dir, out_html)`."""

from splatscan.report.html import build_report, metrics_summary

__all__ = ["build_report", "metrics_summary"]
