namespace pbd::seds {}
