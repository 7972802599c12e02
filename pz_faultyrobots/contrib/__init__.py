"""Task classes and glue for other libraries' runners (BenchMARL); each module imports its
library only when used."""
