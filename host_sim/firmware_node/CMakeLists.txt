# The firmware's host process (issue 5, section 3): to be written.
