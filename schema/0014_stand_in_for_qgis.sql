-- 0014: a stand-in that keeps the migrations numbered without a gap on a
-- branch whose own migration is 0015 while 0014 is another branch's. It
-- changes nothing; it goes when that branch's 0014 arrives.
SELECT 1;
