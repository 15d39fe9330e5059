// Includes a file that calls Exit.
Include "calls_exit.geo";
