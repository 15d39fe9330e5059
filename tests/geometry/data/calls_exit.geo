// Ends with Exit, which gmsh runs by ending the process: refused before gmsh.
Include "rectangle.geo";
Exit;
