# the component runtime
