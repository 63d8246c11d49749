// Live processing: see include/kneeimu/stream.hpp (to be written).
