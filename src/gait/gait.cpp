// The gait stage: see include/kneeimu/gait.hpp (to be written).
