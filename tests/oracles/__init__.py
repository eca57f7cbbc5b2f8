"""Independent reference implementations the tests compare the product against."""
