# In this process, one unit after another: for debugging a spec.
name: debug
