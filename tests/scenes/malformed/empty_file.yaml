# expect: 1 -
# a file with nothing but comments
