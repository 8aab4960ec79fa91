"""What the tool prints: one bounded line per message with control characters escaped (`printed`),
"did you mean" (`suggest`), aligned tables (`console_table`)."""
