"""What a run leaves: the Result, the metrics of the paper (Eq. 40 and the phases), the paper's own
numbers (paper), figures (plotting) and the self-contained report page (report_page)."""
