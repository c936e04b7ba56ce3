# The plant simulator process (issue 5, section 2): to be written.
