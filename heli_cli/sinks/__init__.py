"""The only code that writes files, talks to Rerun or prints to the terminal."""
