"""The learning laws as plain numpy: eq. 6 with its shift and Q-filter (`law`), norm-optimal, a user's own
class, and the linearised loop they share. No FMI in here: both controller FMUs, the analysis and
`scenario new` use them."""
