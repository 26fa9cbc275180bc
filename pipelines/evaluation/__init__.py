"""`make eval`: the paper's Tables 1, 2 and 4 (`run`) from the rows that fill them (`rows`),
reported as means and intervals over sampling seeds (`report`)."""
