// Reading stage: a row source read ahead on its own thread (read.hpp, read_ahead).
#include <condition_variable>
#include <exception>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

#include "kneeimu/read_ahead.hpp"

namespace kneeimu {
namespace {

class ReadAhead final : public ImuRowSource {
public:
    explicit ReadAhead(std::unique_ptr<ImuRowSource> rows)
        : src_(std::move(rows)), source_(src_->source()), device_id_(src_->device_id()), rate_hz_(src_->rate_hz()),
          clock_start_s_(src_->clock_start_s()), counter_origin_(src_->counter_origin()) {
        for (auto& b : blocks_) b.rows.resize(kReadAheadRows);
        for (std::size_t i = 1; i < kBlocks; ++i) free_.push_back(&blocks_[i]);
        cur_ = &blocks_[0];  // empty: the first next() takes a filled block
        thread_ = std::thread([this] { produce(); });
    }
    ~ReadAhead() override {
        {
            std::lock_guard lock(m_);
            stop_ = true;
        }
        cv_.notify_all();
        thread_.join();
    }
    ReadAhead(const ReadAhead&) = delete;
    ReadAhead& operator=(const ReadAhead&) = delete;

    bool next(ImuRow& row) override {
        if (i_ >= cur_->count && !take_block()) return false;
        row = cur_->rows[i_++];
        return true;
    }
    // The rest of the current block, in place: the block goes back to the thread at the next call.
    std::span<const ImuRow> next_rows(ImuRow&) override {
        if (i_ >= cur_->count && !take_block()) return {};
        const std::span<const ImuRow> rows(cur_->rows.data() + i_, cur_->count - i_);
        i_ = cur_->count;
        return rows;
    }
    const std::string& source() const override { return source_; }
    const std::string& device_id() const override { return device_id_; }
    double rate_hz() const override { return rate_hz_; }
    double clock_start_s() const override { return clock_start_s_; }
    CounterOrigin counter_origin() const override { return counter_origin_; }

private:
    struct Block {
        std::vector<ImuRow> rows;  // kReadAheadRows, the first `count` of them read
        std::size_t count = 0;
        std::exception_ptr error;  // met after those rows
        bool end = false;          // no rows after these
    };
    static constexpr std::size_t kBlocks = 4;

    // The current block is used up: the next one with rows, false at the end; throws the error
    // met after the rows handed out.
    bool take_block() {
        while (i_ >= cur_->count) {
            if (cur_->error) std::rethrow_exception(cur_->error);
            if (cur_->end) return false;
            std::unique_lock lock(m_);
            free_.push_back(cur_);
            cv_.notify_all();
            cv_.wait(lock, [this] { return !full_.empty(); });
            cur_ = full_.front();
            full_.erase(full_.begin());
            i_ = 0;
        }
        return true;
    }

    void produce() {
        while (true) {
            Block* b = nullptr;
            {
                std::unique_lock lock(m_);
                cv_.wait(lock, [this] { return stop_ || !free_.empty(); });
                if (stop_) return;
                b = free_.back();
                free_.pop_back();
            }
            b->count = 0;
            try {  // read in place: no copy of each row
                while (b->count < kReadAheadRows && src_->next(b->rows[b->count])) ++b->count;
                b->end = b->count < kReadAheadRows;
            } catch (...) {
                b->error = std::current_exception();
                b->end = true;
            }
            {
                std::lock_guard lock(m_);
                full_.push_back(b);
            }
            cv_.notify_all();
            if (b->end) return;
        }
    }

    std::unique_ptr<ImuRowSource> src_;  // used by the thread only, after the constructor
    std::string source_, device_id_;
    double rate_hz_;
    double clock_start_s_;
    CounterOrigin counter_origin_;
    Block blocks_[kBlocks];
    std::mutex m_;
    std::condition_variable cv_;
    std::vector<Block*> free_, full_;  // full_ in file order
    bool stop_ = false;
    Block* cur_ = nullptr;
    std::size_t i_ = 0;
    std::thread thread_;  // last: started when everything it uses exists
};

}  // namespace

std::unique_ptr<ImuRowSource> read_ahead(std::unique_ptr<ImuRowSource> rows) {
    return std::make_unique<ReadAhead>(std::move(rows));
}

}  // namespace kneeimu
